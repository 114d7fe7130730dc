# The smallest model of the paper's shape (two towers -> LLM -> expert, K=5 groups) on 16 px images:
# for tests and smoke runs that check wiring in seconds. Not for results.
model:
  name: micro
  image_size: 16
  dinov2: {enabled: true, hidden_size: 32, num_layers: 4, num_heads: 2, intermediate_size: 64, patch_size: 8, layer_groups: [0, 0, 1, 2]}
  siglip: {enabled: true, hidden_size: 32, num_layers: 4, num_heads: 2, intermediate_size: 64, patch_size: 8, layer_groups: [0, 0, 1, 2]}
  llm: {hidden_size: 32, num_layers: 4, num_heads: 4, num_kv_heads: 2, intermediate_size: 64, vocab_size: 300, max_text_tokens: 48, layer_groups: [2, 3, 4, 4]}
  expert: {num_heads: 2, intermediate_size: 64}
  latents: [vision.1, vision.2, vision.3, llm.0, llm.1, llm.2, llm.3]
  num_action_queries: 4
