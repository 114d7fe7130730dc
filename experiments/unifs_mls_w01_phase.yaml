# The CPU default, what `make run` trains: experiments/unifs_mls_w01.yaml with sampled FFR block phases
# (train.ffr_phase: sampled, beyond the paper): each step's temporal batch starts a random number of
# steps into the slow groups' blocks, so a group of interval n gets gradient at more, and other,
# positions than 0, n, 2n (unifs/model/ffr.py). Training seeds 0 - 2 (1-thread trainings) solved 93, 93
# and 93 of the fresh Lift episodes 190000 - 190099, and 93, 92 and 91 of 170000 - 170099 where the
# recipe without phases solved 92, 83 and 91 (docs/benchmarks.md, "Sampled FFR phases").
#   make run
base: unifs_mls_w01.yaml
train:
  ffr_phase: sampled
