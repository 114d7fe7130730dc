# The CPU default: the paper's shape (two towers -> projector -> LLM -> expert, K=5 groups)
# at small widths and depths. Group g runs every schedule.intervals[g] steps.
model:
  name: tiny
  image_size: 64
  dinov2:
    enabled: true
    hidden_size: 64
    num_layers: 4
    num_heads: 4
    intermediate_size: 128
    patch_size: 8
    stem: conv  # a small conv stem in place of the linear patch embedding (docs/benchmarks.md: +8 points on Lift)
    layer_groups: [0, 0, 1, 2]
  siglip:
    enabled: true
    hidden_size: 64
    num_layers: 4
    num_heads: 4
    intermediate_size: 128
    patch_size: 8
    stem: conv  # a small conv stem in place of the linear patch embedding (docs/benchmarks.md: +8 points on Lift)
    layer_groups: [0, 0, 1, 2]
  llm:
    hidden_size: 128
    num_layers: 4
    num_heads: 4
    num_kv_heads: 2
    intermediate_size: 256
    vocab_size: 512
    max_text_tokens: 32
    layer_groups: [2, 3, 4, 4]
  expert:
    num_heads: 4
    intermediate_size: 256
    # the raw-token gates start open: with LVI, fresh visual features reach the fast expert blocks
    # only through them, and from 0 they move by at most lr per step
    gate_init: 1.0
  # the LLM reads each camera's 8 x 8 patch grid pooled to 4 x 4 (32 image tokens instead of 128:
  # the LLM was 56 % of the FLOPs); the expert still reads the full grid from the vision latents
  llm_image_pool: 2
  latents: [vision.1, vision.2, vision.3, llm.0, llm.1, llm.2, llm.3]
  num_action_queries: 8
  chunk_size: 8
