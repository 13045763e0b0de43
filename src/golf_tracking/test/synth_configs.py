"""Synthetic-render settings shared by the synth tests (importable: this directory is on pytest's path)."""

from __future__ import annotations

from golf_tracking.core.synth.synthesis import SynthConfig


def quiet(**kw: object) -> SynthConfig:
    """A small, noise-free render with no illumination drift and no distractors (160x120, seed 1);
    ``kw`` overrides any field."""
    base: dict[str, object] = dict(width=160, height=120, noise=0.0, drift=0.0, distractors=False, seed=1)
    base.update(kw)
    return SynthConfig(**base)  # type: ignore[arg-type]  # SynthConfig checks its fields
