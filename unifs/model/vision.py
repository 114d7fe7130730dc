"""Vision towers: the real DINOv2 / SigLIP architectures from transformers, run layer by layer.

We keep only the parts we run (patch embedding, encoder layers), so each layer can be its own
cached computation. Outputs are (N, n_cams, tokens, width); DINOv2's first token is its CLS token,
which `patches()` drops: the LLM and the expert read patch tokens only.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from unifs.config.model_schema import TowerConfig
from unifs.errors import SpecError

# per-tower pixel normalisation used in pre-training (ImageNet statistics / SigLIP's [-1, 1])
PIXEL_STATS = {
    "dinov2": ((0.485, 0.456, 0.406), (0.229, 0.224, 0.225)),
    "siglip": ((0.5, 0.5, 0.5), (0.5, 0.5, 0.5)),
}
CLS_TOKENS = {"dinov2": 1, "siglip": 0}


def build_hf_tower(name: str, cfg: TowerConfig, image_size: int, attention: str) -> nn.Module:
    from transformers import Dinov2Config, Dinov2Model, SiglipVisionConfig, SiglipVisionModel

    model_cls = {"dinov2": Dinov2Model, "siglip": SiglipVisionModel}[name]
    if cfg.pretrained_dir:
        model = model_cls.from_pretrained(cfg.pretrained_dir, attn_implementation=attention)
        check_pretrained(name, cfg, model.config)
        return model
    shape = dict(
        hidden_size=cfg.hidden_size, num_hidden_layers=cfg.num_layers, num_attention_heads=cfg.num_heads,
        patch_size=cfg.patch_size, image_size=image_size, attn_implementation=attention,
    )
    if name == "dinov2":  # DINOv2 states its MLP width as an integer ratio (checked by the schema)
        model = Dinov2Model(Dinov2Config(mlp_ratio=cfg.intermediate_size // cfg.hidden_size, **shape))
    else:
        model = SiglipVisionModel(SiglipVisionConfig(intermediate_size=cfg.intermediate_size, vision_use_head=False, **shape))
    if cfg.pos_init == "sincos":
        set_sincos_positions(name, model, image_size // cfg.patch_size)
    if cfg.stem == "conv":
        set_conv_stem(name, model, ConvStem(cfg.hidden_size, cfg.patch_size, cfg.stem_channels))
    return model


class ConvStem(nn.Module):
    """Pixels (M, 3, H, W) -> the patch grid (M, width, H / patch, W / patch), like the ViT patch
    embedding, but in two convolutions: patches of half the size (patch / 2, `channels` wide),
    GroupNorm and GELU, then a 3x3 convolution of stride 2 over that finer grid. Each token then sees
    an overlapping 1.5-patch neighbourhood through a non-linearity instead of one linear map of its
    own patch: the spatial bias of the convolutional trunks that learn manipulation from few pixels
    (robomimic's ResNet18, diffusion_policy). The tower's transformer layers stay as they are."""

    def __init__(self, width: int, patch: int, channels: int):
        super().__init__()
        if patch % 2:  # the schema refuses such a spec (ModelConfig.validate)
            raise ValueError(f"a conv stem needs an even patch size, got {patch}")
        half = patch // 2
        self.net = nn.Sequential(
            nn.Conv2d(3, channels, half, stride=half), nn.GroupNorm(math.gcd(8, channels), channels), nn.GELU(),
            nn.Conv2d(channels, width, 3, stride=2, padding=1),
        )

    @property
    def weight(self) -> torch.Tensor:  # transformers casts pixels to the patch embedding's weight dtype
        return self.net[-1].weight

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        return self.net(pixels)


def set_conv_stem(name: str, model: nn.Module, stem: ConvStem) -> None:
    if name == "dinov2":
        model.embeddings.patch_embeddings.projection = stem
    else:
        model.embeddings.patch_embedding = stem


def sincos_2d(grid: int, width: int) -> torch.Tensor:
    """(grid * grid, width) MAE-style table: sin and cos of the row, then of the column, at width / 4
    geometric frequencies each. Random position embeddings start about 10x smaller than the patch
    features, so a tower trained from scratch first learns what is in the image, only slowly where."""
    if width % 4:  # the schema refuses such a spec (ModelConfig.validate)
        raise ValueError(f"a sine-cosine position table needs a width divisible by 4, got {width}")
    quarter = width // 4
    omega = 1.0 / 10000 ** (torch.arange(quarter, dtype=torch.float64) / quarter)
    rows, cols = torch.meshgrid(torch.arange(grid), torch.arange(grid), indexing="ij")
    angles = [c.flatten()[:, None].double() * omega for c in (rows, cols)]
    return torch.cat([f(a) for a in angles for f in (torch.sin, torch.cos)], dim=1).float()


@torch.no_grad()
def set_sincos_positions(name: str, model: nn.Module, grid: int) -> None:
    table = sincos_2d(grid, model.config.hidden_size)
    if name == "dinov2":  # (1, 1 + patches, width): the CLS slot gets zeros
        pos = model.embeddings.position_embeddings
        pos.zero_()
        pos[0, 1:] = table
    else:
        model.embeddings.position_embedding.weight.copy_(table)


def check_pretrained(name: str, cfg: TowerConfig, hf) -> None:
    got = {"hidden_size": hf.hidden_size, "num_layers": hf.num_hidden_layers, "patch_size": hf.patch_size}
    want = {"hidden_size": cfg.hidden_size, "num_layers": cfg.num_layers, "patch_size": cfg.patch_size}
    if got != want:
        raise SpecError(f"model.{name}.pretrained_dir={cfg.pretrained_dir}: checkpoint has {got}, the spec says {want}")


class VisionTower(nn.Module):
    def __init__(self, name: str, cfg: TowerConfig, image_size: int, attention: str):
        super().__init__()
        hf = build_hf_tower(name, cfg, image_size, attention)
        self.name, self.image_size, self.cls_tokens = name, image_size, CLS_TOKENS[name]
        self.width = hf.config.hidden_size
        self.embeddings = hf.embeddings
        if name == "dinov2":
            self.embeddings.mask_token = None  # only for masked pre-training; would get no gradient
        self.layers = hf.encoder.layer if name == "dinov2" else hf.encoder.layers
        # SigLIP's layers take an attention mask positionally; DINOv2's take none (transformers 5.17)
        # or an optional one (later releases)
        self.layer_args = () if name == "dinov2" else (None,)
        # a checkpoint trained at another resolution needs its position embeddings interpolated
        self.interpolate = hf.config.image_size != image_size
        mean, std = (torch.tensor(v) for v in PIXEL_STATS[name])
        # (x / 255 - mean) / std as one multiply-add on the 0..255 values
        self.register_buffer("scale", 1.0 / (255.0 * std), persistent=False)
        self.register_buffer("shift", -mean / std, persistent=False)

    def pixels(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 (M, H, W, 3) -> normalised float (M, 3, image_size, image_size)."""
        x = torch.addcmul(self.shift, images.float(), self.scale).permute(0, 3, 1, 2)  # normalised in HWC: fast
        if x.shape[-2:] != (self.image_size, self.image_size):
            x = F.interpolate(x, size=(self.image_size, self.image_size), mode="bilinear", align_corners=False)
        return x

    def embed(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 (N, n_cams, H, W, 3) -> tokens (N, n_cams, tokens, width)."""
        n, cams = images.shape[:2]
        x = self.pixels(images.flatten(0, 1))
        if self.name == "dinov2":
            h = self.embeddings(x)  # interpolates its position embeddings itself when the grid differs
        else:
            h = self.embeddings(x, interpolate_pos_encoding=self.interpolate)
        return h.unflatten(0, (n, cams))

    def layer(self, i: int, h: torch.Tensor) -> torch.Tensor:
        n, cams = h.shape[:2]
        return self.layers[i](h.flatten(0, 1), *self.layer_args).unflatten(0, (n, cams))

    def patches(self, h: torch.Tensor) -> torch.Tensor:
        """(N, n_cams, tokens, width) -> patch tokens of both cameras (N, n_cams * patches, width)."""
        return h[:, :, self.cls_tokens:].flatten(1, 2)
