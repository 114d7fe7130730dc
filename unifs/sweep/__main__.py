"""python -m unifs.sweep sweeps/NAME.yaml — not implemented yet (issue 6); exits non-zero."""
import sys

if __name__ == "__main__":
    print("error: the sweep runner is not implemented yet (issue 6: 'Sweep runner'); "
          "train and evaluate single specs with python -m unifs.train / unifs.evaluate meanwhile",
          file=sys.stderr)
    sys.exit(3)
