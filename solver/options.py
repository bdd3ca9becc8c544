"""Solver options: every tolerance and cap, named, with its unit and one default."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

from solver.errors import InvalidOptionError

Method = Literal["newton", "plain"]


@dataclass(frozen=True, slots=True)
class Options:
    """Numerical options of a fit. Lengths are relative to the larger bounding-box side.

    Attributes
    ----------
    tolerance : float
        Convergence threshold on the change of every middle control point (unit box), λ and
        t in one step. Default 1e-12.
    residual_tolerance : float
        Sanity bound: the sum of squared residuals (interpolation in unit-box units, vertex
        condition as a cosine, |κ| condition relative) must also be below this at convergence.
        It is loose because sliver segments (a very sharp turn at a point) keep their rows at
        a rounding floor of about 1e-6; the step size is the criterion. Default 1e-10.
    max_iterations : int
        Cap on plain plus Newton steps of one solve attempt (automatic rational weights may
        retry at raised tensions, each attempt with this cap); reaching it is reported, not
        raised. Default 5000.
    method : {"newton", "plain"}
        ``"newton"``: plain warm-up, then semismooth Newton with an active set on t.
        ``"plain"``: the paper's Algorithm 1 alone (for comparison; linear and slow).
    warmup : int
        Plain iterations before the first Newton attempt on a cold start. Default 3.
    switch : float
        Plain iterations continue until their step is below this. Default 0.05.
    newton_attempt : int
        Newton steps one attempt may take before it is undone. Default 30.
    halvings : int
        Line-search halvings a Newton step may try. Default 8.
    merge_tolerance : float
        Consecutive points closer than this (relative to the bounding-box diagonal) are one
        point. Default 1e-9.
    collinear_tolerance : float
        An input whose points all lie within this distance (relative to the diagonal) of one
        line is treated as straight: a straight curve through its first and last point,
        within this distance of the others (the distance is reported). Default 1e-7: closer
        to a line, rounding in float64 decides where a κ-curve's segments have their
        curvature maxima (their vertex parameter divides the polygon's rounding errors by
        its tiny bend), and the solve fails on most such inputs (600 random near-line inputs,
        with the rounding-floor stop: within 1e-8 of the size 4 of 239 converged, 1e-8–1e-7
        37 of 89, 1e-7–3e-7 40 of 50; the default was 1e-12).
    samples : int
        Samples of |κ| per segment for the diagnostics. Default 64.
    peak_tolerance : float
        A curvature maximum farther than this from its input point (relative to the
        diagonal) is reported as off its point. Default 1e-6.
    """

    tolerance: float = 1e-12
    residual_tolerance: float = 1e-10
    max_iterations: int = 5000
    method: Method = "newton"
    warmup: int = 3
    switch: float = 0.05
    newton_attempt: int = 30
    halvings: int = 8
    merge_tolerance: float = 1e-9
    collinear_tolerance: float = 1e-7
    samples: int = 64
    peak_tolerance: float = 1e-6

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> Options:
        """Build options from keyword arguments, rejecting unknown names and bad values."""
        if not kwargs and cls is Options:
            return _DEFAULT  # frozen: the defaults once (a refit loop's fit calls pass none)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise InvalidOptionError(
                f"unknown option(s) {unknown}; known: {sorted(names)}", field=f"options.{unknown[0]}"
            )
        opts = cls(**kwargs)
        opts.validate()
        return opts

    def validate(self) -> None:
        """Raise :class:`InvalidOptionError` naming the first out-of-range field."""
        positive = ("tolerance", "residual_tolerance", "switch", "merge_tolerance",
                    "collinear_tolerance", "peak_tolerance")  # fmt: skip
        for name in positive:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 < float(v) < 1.0:
                raise InvalidOptionError(
                    f'option "{name}" must be a number in (0, 1)', field=f"options.{name}"
                )
        ranges = {"max_iterations": (1, 100_000), "warmup": (0, 10_000), "newton_attempt": (1, 1000),
                  "halvings": (0, 60), "samples": (4, 4096)}  # fmt: skip
        for name, (lo, hi) in ranges.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise InvalidOptionError(
                    f'option "{name}" must be an integer in [{lo}, {hi}]', field=f"options.{name}"
                )
        if self.method not in ("newton", "plain"):
            raise InvalidOptionError('option "method" must be "newton" or "plain"', field="options.method")


_DEFAULT = Options()
