"""Instruction tokenisers: a byte-level one needing no download, or a local Qwen tokenizer."""
from __future__ import annotations

import torch


class ByteTokenizer:
    """UTF-8 bytes shifted by one (ids 1..256); id 0 pads. Fits any vocab_size >= 257."""

    pad_id = 0

    def __init__(self, length: int):
        self.length = length

    def __call__(self, texts: list[str]) -> torch.Tensor:
        ids = torch.full((len(texts), self.length), self.pad_id, dtype=torch.long)
        for row, text in enumerate(texts):
            data = list(text.encode("utf-8"))[: self.length]
            ids[row, : len(data)] = torch.tensor(data, dtype=torch.long) + 1
        return ids


class PretrainedTokenizer:
    """AutoTokenizer from a local directory, padded / truncated to a fixed length."""

    def __init__(self, directory: str, length: int):
        from transformers import AutoTokenizer

        self.tok = AutoTokenizer.from_pretrained(directory)
        pad = self.tok.pad_token_id if self.tok.pad_token_id is not None else self.tok.eos_token_id
        if pad is None:
            raise ValueError(f"tokenizer in {directory} has neither a pad nor an eos token")
        self.pad_id = int(pad)
        self.length = length

    def __call__(self, texts: list[str]) -> torch.Tensor:
        rows = [self.tok(t, add_special_tokens=False)["input_ids"][: self.length] for t in texts]
        ids = torch.full((len(texts), self.length), self.pad_id, dtype=torch.long)
        for row, data in enumerate(rows):
            ids[row, : len(data)] = torch.tensor(data, dtype=torch.long)
        return ids


def tokenised_alike(texts: list[str], ids: torch.Tensor) -> list[tuple[str, str]]:
    """Pairs of different texts whose token ids (`ids`, one row per text) are the same: truncation
    made them one instruction."""
    first: dict[tuple[int, ...], str] = {}
    pairs = []
    for text, row in zip(texts, ids.tolist()):
        other = first.setdefault(tuple(row), text)
        if other != text:
            pairs.append((other, text))
    return pairs


def build_tokenizer(pretrained_dir: str, length: int) -> ByteTokenizer | PretrainedTokenizer:
    return PretrainedTokenizer(pretrained_dir, length) if pretrained_dir else ByteTokenizer(length)
