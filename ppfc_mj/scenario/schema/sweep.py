"""Schema of a sweep file (``ppfc-mj sweep``): the base scenario, how many samples, what varies.

``docs/sweeps.md`` documents every key with its default and meaning. A ``vary`` entry maps a
scenario key path (as ``--set`` spells it: ``funnel.rho0``, ``drones[1].position``,
``truth.force[0].amplitude``) to one distribution; whether the key exists in the base scenario
is checked when the sweep is planned (:mod:`ppfc_mj.sweep.spec`), not here.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from ppfc_mj.scenario.schema.types import Float, Int, NonNegFloat, PosFloat, Seed, Strict

__all__ = ["Distribution", "SweepConfig", "DISTRIBUTIONS", "DEFAULT_TIMEOUT_S"]

DISTRIBUTIONS = ("uniform", "normal", "jitter", "choice", "grid")
"""The distributions a ``vary`` entry may name (one per entry)."""
DEFAULT_TIMEOUT_S = 600.0
"""``timeout``: the wall-clock limit of one run, s (a run past it is a ``timeout`` row)."""


class Distribution(Strict):
    """One ``vary`` entry: exactly one of its keys.

    - ``uniform: [low, high]``: a number uniform in ``[low, high]``;
    - ``normal: [mean, sd]``: a normal number;
    - ``jitter: a``: the base value (a number or a list of numbers) plus, per entry, a number
      uniform in ``[-a, a]``;
    - ``choice: [v0, v1, ...]``: one of the values, each equally likely;
    - ``grid: [v0, v1, ...]``: the values in turn, sample ``k`` taking ``v[k mod len]`` (several
      grid keys are crossed, see :func:`ppfc_mj.sweep.spec.grid_index`).
    """

    uniform: tuple[Float, Float] | None = None
    normal: tuple[Float, NonNegFloat] | None = None
    jitter: PosFloat | None = None
    choice: Annotated[tuple[Any, ...], Field(min_length=1)] | None = None
    grid: Annotated[tuple[Any, ...], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _one(self) -> Distribution:
        given = [name for name in DISTRIBUTIONS if getattr(self, name) is not None]
        if len(given) != 1:
            what = ", ".join(given) if given else "none"
            raise ValueError(
                f"give exactly one distribution of {', '.join(DISTRIBUTIONS)} (got {what})"
            )
        if self.uniform is not None and self.uniform[0] > self.uniform[1]:
            raise ValueError(f"uniform: [low, high] needs low <= high (got {list(self.uniform)})")
        return self

    @property
    def kind(self) -> str:
        """The name of the one distribution given."""
        return next(name for name in DISTRIBUTIONS if getattr(self, name) is not None)

    @property
    def args(self) -> Any:
        """Its parameters as written."""
        return getattr(self, self.kind)


class SweepConfig(Strict):
    """A sweep file: ``base`` flown ``samples`` times with the ``vary`` keys drawn per sample."""

    name: Annotated[str, Field(min_length=1)] | None = None  # default: the file's stem
    description: str = ""
    base: Annotated[str, Field(min_length=1)]  # the base scenario, relative to the sweep file
    samples: Annotated[Int, Field(ge=1, le=1_000_000)]
    seed: Seed = 0  # numpy SeedSequence(seed): sample k gets child k
    duration: Annotated[Float, Field(gt=0, le=3600)] | None = None  # s; None: the base's
    controllers: Annotated[tuple[str, ...], Field(min_length=1)] | None = None  # paired
    vary: dict[str, Distribution] = {}
    timeout: PosFloat = DEFAULT_TIMEOUT_S  # s of wall time per run
    on_breach: Literal["stop", "continue"] = "continue"  # controller.on_breach of every run

    @field_validator("controllers")
    @classmethod
    def _distinct(cls, kinds: tuple[str, ...] | None) -> tuple[str, ...] | None:
        if kinds is not None:
            twice = sorted({k for k in kinds if kinds.count(k) > 1})
            if twice:
                raise ValueError(f"{', '.join(twice)} named twice")
        return kinds
