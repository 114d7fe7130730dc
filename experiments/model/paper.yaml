# The paper's architecture (docs/method.md §2, paper appendix Table 5): DINOv2-L/14 + SigLIP so400m/14
# -> projector -> Qwen2.5-0.5B, 24 latent vectors, 24 action-expert blocks, K=5 groups.
# Group g runs every schedule.intervals[g] steps; with ratio_16x: [1, 2, 4, 8, 16].
model:
  name: paper
  image_size: 224
  dinov2:
    enabled: true
    hidden_size: 1024
    num_layers: 24
    num_heads: 16
    intermediate_size: 4096
    patch_size: 14
    # layers 0-11 -> group 0 (1), 12-17 -> group 1 (2), 18-23 -> group 2 (4)
    layer_groups: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 2]
  siglip:
    enabled: true
    hidden_size: 1152
    num_layers: 27
    num_heads: 16
    intermediate_size: 4304
    patch_size: 14
    # layers 0-11 -> group 0 (1), 12-17 -> group 1 (2), 18-26 -> group 2 (4)
    layer_groups: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 2, 2, 2, 2]
  llm:
    hidden_size: 896
    num_layers: 24
    num_heads: 14
    num_kv_heads: 2
    intermediate_size: 4864
    rope_theta: 1000000.0
    vocab_size: 151936
    max_text_tokens: 64
    # layers 0-2 -> group 2 (4), 3-11 -> group 3 (8), 12-23 -> group 4 (16)
    layer_groups: [2, 2, 2, 3, 3, 3, 3, 3, 3, 3, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4]
  expert:
    num_heads: 14
    intermediate_size: 3584
  # vision 7-11 (interval 1), 13-17 (2); LLM 0-2 (4), 8-11 (8), 12-15 and 21-23 (16)
  latents: [vision.7, vision.8, vision.9, vision.10, vision.11, vision.13, vision.14, vision.15, vision.16, vision.17, llm.0, llm.1, llm.2, llm.8, llm.9, llm.10, llm.11, llm.12, llm.13, llm.14, llm.15, llm.21, llm.22, llm.23]
  num_action_queries: 64
  chunk_size: 8
  action_dim: 7
  proprio_dim: 8
