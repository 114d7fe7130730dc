# The paper's LIBERO-Goal run (paper section 4, "Implementation Details"; docs/method.md §2, §5, §9): the
# docs/method.md §2 model (DINOv2-L/14 + SigLIP so400m/14 -> Qwen2.5-0.5B, 24 latents, 24 expert blocks),
# 5 groups at intervals [1, 2, 4, 8, 16], W_max = 128, K' = 16 samples of one trajectory per GPU on
# 4 GPUs (global batch 64 = 4 trajectories), AdamW at a constant 1e-5, chunks of 8 executed 8 steps.
# It builds on experiments/paper_libero_spatial.yaml (`base:`); only the suite differs.
#
#   make install-libero
#   torchrun --nproc_per_node=4 -m unifs.train experiments/paper_libero_goal.yaml \
#       model.dinov2.pretrained_dir=/weights/dinov2-large \
#       model.siglip.pretrained_dir=/weights/siglip-so400m-patch14-224 \
#       model.llm.pretrained_dir=/weights/Qwen2.5-0.5B \
#       data.folder=data/libero/libero_goal
#   python -m unifs.evaluate runs/paper_libero_goal-<training hash> eval.workers=4
#
# Each pretrained_dir is a local Hugging Face checkpoint directory, loaded with from_pretrained
# (nothing is downloaded); the LLM's also brings its tokenizer. Empty = random initialisation.
# data.folder holds the suite's 10 demo files as LIBERO distributes them (<task name>_demo.hdf5), one
# policy trains on all of them, each file with its own instruction (docs/tasks.md, "Suites"); add
# data.task_sampling=balanced to draw every task equally often instead of in proportion to its demos.
base: paper_libero_spatial.yaml
defaults:
  - task: libero_goal
