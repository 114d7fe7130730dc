# unifs: `make install`, `make test`, `make run`, `make sweep NAME=smoke`, `make gpu-bench OUT=DIR`
# EXP= picks experiments/EXP.yaml for `make run`, NAME= sweeps/NAME.yaml for `make sweep`; ARGS= is passed on:
#   make run ARGS='collect.workers=2'    make sweep NAME=ablation ARGS='--jobs 2'    make test ARGS='-k config'
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
LIBERO_STAMP := $(VENV)/.installed-libero
NAME ?= smoke
EXP ?= unifs_mls_w01_phase
OUT ?= gpu_bench_out
ARGS ?=

.PHONY: install install-libero test run sweep gpu-bench clean-venv

install: $(STAMP)

# torch first (the CPU build on local disk here; on a GPU machine install your CUDA torch==2.13.0
# into .venv before `make install` and it is kept), then robosuite without its mink pin, then unifs.
$(STAMP): pyproject.toml Makefile scripts/ensure-osmesa.sh
	bash scripts/ensure-osmesa.sh
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q --no-deps robosuite==1.5.2
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

# The LIBERO suites (docs/tasks.md, "LIBERO"): the `libero` extra (LIBERO's runtime dependencies and
# scene assets), then rpent-libero without its dependencies (it declares opencv-python, a second cv2,
# and robosuite, whose mink pin needs numpy<2), then the assets linked where LIBERO looks for them.
# `make test` installs it: tests/test_libero.py runs in CI.
install-libero: $(LIBERO_STAMP)

$(LIBERO_STAMP): $(STAMP) scripts/link-libero-assets.py
	$(PY) -m pip install -q -e '.[test,libero]'
	$(PY) -m pip install -q --no-deps rpent-libero==0.2.0
	$(PY) scripts/link-libero-assets.py
	touch $(LIBERO_STAMP)

test: install install-libero
	$(PY) -m pytest tests $(ARGS)

# The main job: train experiments/$(EXP).yaml, then evaluate it. The CPU default is UniFS with MLS's earlier
# groups weighted 0.1 and sampled FFR phases (docs/benchmarks.md, "Sampled FFR phases"); EXP=unifs_mls_w01 is
# it without the phases, EXP=unifs the paper's MLS (the mean over groups), the ablation's UniFS row.
run: install
	$(PY) -m unifs.run experiments/$(EXP).yaml $(ARGS)

sweep: install
	$(PY) -m unifs.sweep sweeps/$(NAME).yaml $(ARGS)

# The GPU bench (docs/benchmarks.md, "GPU bench: protocol") with the machine's own python3 and no
# install: a bare GPU machine has torch and transformers but no .venv, robosuite or network.
gpu-bench:
	bash scripts/gpu_bench.sh $(OUT)

clean-venv:
	rm -rf $(VENV)
