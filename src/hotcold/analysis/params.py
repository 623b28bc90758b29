"""The parameters of the section-4 analyses: each analysis's grid and study sizes as a
pydantic model, the one place where each parameter's description, unit, default and bounds
are stated.

* :class:`GeometricParams` - 4.1, the angles drawn and the step length;
* :class:`NumericalParams` - 4.2, the φ, ε and θ ranges;
* :class:`ExhaustiveParams` - 4.3, the φ, β, ρ and τ ranges and the step cap;
* :class:`ConvergenceParams` - 4.4, φ and the sizes of the simulated check.

A range is two fields, its lowest and its highest, and may not be empty; the largest jobs
(:data:`MAX_NUMERICAL_CELLS`, :data:`MAX_CASES`, :data:`MAX_WALK_STEPS`, estimated from the
parameters before any work) are refused too. The analysis functions check their parameters
through these models (``Params.checked(...)``: a :class:`~hotcold.errors.ConfigError` naming
the fields), and ``hotcold analyze`` builds its options from their fields
(``hotcold.cli.field_options``) and its usage errors from their errors, naming the options.

This module imports neither numpy nor numba nor SymPy: the command line reads it for its help.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Self

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import PydanticCustomError

from hotcold.errors import ConfigError
from hotcold.fields import field_errors, fields_error

__all__ = [
    "MAX_CASES",
    "MAX_NUMERICAL_CELLS",
    "MAX_WALK_STEPS",
    "AnalysisParams",
    "ConvergenceParams",
    "ExhaustiveParams",
    "GeometricParams",
    "NumericalParams",
    "WholeAngle",
]

#: the largest jobs an analysis starts (estimated from its parameters before any work)
MAX_NUMERICAL_CELLS = 20_000_000  # phi x epsilon x theta trials: about 40 s here
MAX_CASES = 5_000_000  # convergence: random geometries (about 0.5 GB)
MAX_WALK_STEPS = 100_000_000  # convergence: walks x steps per walk

#: a rotation angle of the construction and of the lemmas: any finite angle in (0, 360) deg
Angle = Annotated[float, Field(gt=0, lt=360, allow_inf_nan=False)]
#: a rotation angle of the static analyses' grids: a whole degree in [1, 359]
WholeAngle = Annotated[int, Field(ge=1, le=359)]
#: a target angle, direction or deviation of a grid: a whole degree in [0, 359]
Degree = Annotated[int, Field(ge=0, le=359)]
#: a distance of the exhaustive walks, in step lengths
Distance = Annotated[int, Field(ge=1, le=100_000)]


def _meta(option: str, unit: str | None = None, note: str | None = None) -> dict[str, str]:
    """A field's metadata: its option's name, its unit and a note for its help."""
    extra = {"option": option}
    extra.update({k: v for k, v in (("unit", unit), ("note", note)) if v is not None})
    return extra


class AnalysisParams(BaseModel):
    """The parameters of one analysis; ``ranges`` names its (lowest, highest) field pairs,
    each a range that may not be empty."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    ranges: ClassVar[tuple[tuple[str, str], ...]] = ()

    @model_validator(mode="after")
    def _ranges_not_empty(self) -> Self:
        for lo, hi in self.ranges:
            low, high = getattr(self, lo), getattr(self, hi)
            if low > high:
                raise fields_error((lo, hi), f"the range is empty: {low} > {high}")
        return self

    @classmethod
    def checked(cls, **values: Any) -> Self:
        """The parameters ``values`` (the rest the fields' defaults), or a
        :class:`~hotcold.errors.ConfigError` that names each wrong field and its range."""
        try:
            return cls(**values)
        except ValidationError as exc:
            errors = field_errors(exc, cls)
            text = "; ".join(f"{'/'.join(names) or '(parameters)'}: {m}" for names, m in errors)
            raise ConfigError(text) from None


class GeometricParams(AnalysisParams):
    """Section 4.1: the constructions drawn."""

    phis: tuple[Angle, ...] = Field(
        (120.0, 144.0),
        min_length=1,
        description="rotation angles φ to draw",
        json_schema_extra=_meta("phi", "degrees", "Repeatable."),
    )
    step: float = Field(
        10.0,
        gt=0,
        le=1e6,
        allow_inf_nan=False,
        description="step length",
        json_schema_extra=_meta("step", "distance units"),
    )


class _PhiRange(AnalysisParams):
    """The whole-degree rotation angles of a static analysis's grid."""

    phi_min: WholeAngle = Field(
        121, description="lowest rotation angle φ", json_schema_extra=_meta("phi-min", "degrees")
    )
    phi_max: WholeAngle = Field(
        143, description="highest rotation angle φ", json_schema_extra=_meta("phi-max", "degrees")
    )

    ranges = (("phi_min", "phi_max"),)


class NumericalParams(_PhiRange):
    """Section 4.2: the rotation angles φ, deviations ε and target angles θ solved for."""

    eps_min: Degree = Field(
        0, description="lowest deviation ε", json_schema_extra=_meta("eps-min", "degrees")
    )
    eps_max: Degree = Field(
        30, description="highest deviation ε", json_schema_extra=_meta("eps-max", "degrees")
    )
    theta_min: Degree = Field(
        0, description="lowest target angle θ", json_schema_extra=_meta("theta-min", "degrees")
    )
    theta_max: Degree = Field(
        359, description="highest target angle θ", json_schema_extra=_meta("theta-max", "degrees")
    )

    ranges = (*_PhiRange.ranges, ("eps_min", "eps_max"), ("theta_min", "theta_max"))

    @property
    def cells(self) -> int:
        """The φ × ε × θ trials."""
        return (
            (self.phi_max - self.phi_min + 1)
            * (self.eps_max - self.eps_min + 1)
            * (self.theta_max - self.theta_min + 1)
        )

    @model_validator(mode="after")
    def _not_too_large(self) -> Self:
        if self.cells > MAX_NUMERICAL_CELLS:
            raise fields_error(
                ("phi_min", "phi_max", "eps_min", "eps_max"),
                f"{self.cells:,} phi x epsilon x theta trials is more than the "
                f"{MAX_NUMERICAL_CELLS:,} a numerical analysis runs (about 40 s); narrow the "
                "phi or epsilon range",
            )
        return self


class ExhaustiveParams(_PhiRange):
    """Section 4.3: the rotation angles φ, target directions β, target distances ρ and halt
    distances τ of the walks, and the step cap."""

    beta_min: Degree = Field(
        0, description="lowest target direction β", json_schema_extra=_meta("beta-min", "degrees")
    )
    beta_max: Degree = Field(
        359,
        description="highest target direction β",
        json_schema_extra=_meta("beta-max", "degrees"),
    )
    rho_min: Distance = Field(
        10,
        description="lowest target distance ρ",
        json_schema_extra=_meta("rho-min", "step lengths"),
    )
    rho_max: Distance = Field(
        100,
        description="highest target distance ρ",
        json_schema_extra=_meta("rho-max", "step lengths"),
    )
    tau_min: Distance = Field(
        1, description="lowest halt distance τ", json_schema_extra=_meta("tau-min", "step lengths")
    )
    tau_max: Distance = Field(
        10,
        description="highest halt distance τ",
        json_schema_extra=_meta("tau-max", "step lengths"),
    )
    max_steps: int = Field(
        10_000,
        ge=1,
        le=100_000_000,
        description="step cap of a walk",
        json_schema_extra=_meta(
            "max-steps",
            "steps",
            "Walks proven never to halt stop early, the others at the cap.",
        ),
    )

    ranges = (
        *_PhiRange.ranges,
        ("beta_min", "beta_max"),
        ("rho_min", "rho_max"),
        ("tau_min", "tau_max"),
    )


class ConvergenceParams(AnalysisParams):
    """Section 4.4: the rotation angle φ of Lemma 2's thresholds and the sizes of the
    simulated check of Lemmas 1 and 2."""

    phi: Angle = Field(
        137.0,
        description="Hot-Cold rotation angle φ on cold",
        json_schema_extra=_meta("phi", "degrees", "Lemma 2 is undefined at 90, 180 and 270."),
    )
    cases: int = Field(
        100_000,
        ge=0,
        le=MAX_CASES,
        description="random geometries to check",
        json_schema_extra=_meta("cases"),
    )
    walks: int = Field(
        200,
        ge=0,
        le=1_000_000,
        description="Hot-Cold walks to check",
        json_schema_extra=_meta("walks"),
    )
    walk_steps: int = Field(
        400,
        ge=1,
        le=1_000_000,
        description="steps per walk",
        json_schema_extra=_meta(
            "walk-steps", note=f"Walks x steps per walk at most {MAX_WALK_STEPS:,}."
        ),
    )
    target_step: float = Field(
        0.3,
        ge=0,
        allow_inf_nan=False,
        description="target's random-walk step per cycle",
        json_schema_extra=_meta("target-step", "robot steps"),
    )
    seed: int = Field(0, ge=0, description="random seed", json_schema_extra=_meta("seed"))

    @field_validator("phi")
    @classmethod
    def _lemma2_defined(cls, phi: float) -> float:
        if any(math.isclose(phi, deg, abs_tol=1e-9) for deg in (90.0, 180.0, 270.0)):
            raise PydanticCustomError(
                "lemma2_undefined",
                f"Lemma 2 is undefined at phi = {phi:g}: its thresholds divide by sin(phi) and "
                "sin(2 phi), which vanish at 90, 180 and 270 deg",
            )
        return phi

    @model_validator(mode="after")
    def _not_too_long(self) -> Self:
        if self.walks * self.walk_steps > MAX_WALK_STEPS:
            raise fields_error(
                ("walks", "walk_steps"),
                f"{self.walks:,} walks x {self.walk_steps:,} steps is more than the "
                f"{MAX_WALK_STEPS:,} steps a convergence check runs",
            )
        return self
