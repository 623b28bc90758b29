"""Hot-Cold's options (the follower itself is ``hotcold.policies.hotcold``, which declares
them as its options). They live apart from the compiled step so that the command line reads
their fields (description, unit, default, bounds) for its help without importing numba."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from hotcold.policies.follower import PolicyConfig
from hotcold.registry import ESTIMATORS, HOTCOLD_VARIANTS

__all__ = ["EstimatorName", "HotColdConfig", "VariantName"]

#: part of Hot-Cold's follower (``hotcold._jit_cache``): an edit here re-keys Hot-Cold's
#: generated code only, not the shared cache (which the help's import of it would pull in)
__hotcold_plugin__ = True

VariantName = Literal[tuple(HOTCOLD_VARIANTS)]  # type: ignore[valid-type]
EstimatorName = Literal[tuple(ESTIMATORS)]  # type: ignore[valid-type]


class HotColdConfig(PolicyConfig):
    """Hot-Cold's options (Algorithm 1; the paper's values as defaults)."""

    name: Literal["hotcold"] = "hotcold"
    sws: int = Field(
        4,
        ge=1,
        le=1000,
        description="samples window size SWS",
        json_schema_extra={"option": "sws", "unit": "readings"},
    )
    phi_deg: float = Field(
        137.0,
        gt=0,
        lt=360,
        allow_inf_nan=False,
        description="Hot-Cold rotation angle φ on cold",
        json_schema_extra={"option": "phi", "unit": "degrees"},
    )
    rotation: Literal["ccw", "cw"] = Field(
        "ccw", description="sense of the rotation: counter-clockwise (ccw) or clockwise (cw)"
    )
    variant: VariantName = Field(
        "algorithm1",
        description="cycle logic: the paper's Algorithm 1, the published simulator's "
        "(reference) or the published robot program's (prototype)",
        json_schema_extra={"option": "variant"},
    )
    estimator: EstimatorName = Field(
        "mean",
        description="window estimator: how a window becomes one value",
        json_schema_extra={"option": "estimator"},
    )
    memory: int = Field(
        2,
        ge=2,
        le=100,
        description="prototype variant: window values M analysed together (hot >= cold)",
    )
    sliding: bool = Field(
        False,
        description="prototype variant: a full window drops only its oldest reading "
        "(sliding) instead of all of them",
    )
    kalman_q: float = Field(
        1.0,
        gt=0,
        le=1e6,
        allow_inf_nan=False,
        description="Kalman process noise Q",
        json_schema_extra={"unit": "dB²"},
    )
    kalman_r: float = Field(
        1.0,
        gt=0,
        le=1e6,
        allow_inf_nan=False,
        description="Kalman observation-noise covariance R",
        json_schema_extra={"option": "kalman-r", "unit": "dB²"},
    )
