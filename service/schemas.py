"""Request and response models; the one place HTTP data becomes solver input and back."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from solver import FAMILIES, PLANNED_FAMILIES
from solver.raster.pipeline import RATIONAL_TENSION

Number = Annotated[float, Field(allow_inf_nan=False)]
Coordinate = Annotated[float, Field(allow_inf_nan=False, ge=-1e12, le=1e12)]
Point = Annotated[list[Coordinate], Field(min_length=2, max_length=2, description="[x, y]")]

STRICT = ConfigDict(strict=True, extra="forbid")


PositiveNumber = Annotated[float, Field(gt=0, allow_inf_nan=False)]
WeightRule = Literal["unit", "half-angle", "min-eccentricity", "clamped"]


class CurveOptions(BaseModel):
    """Numerical options of every family, and the family parameters. Unknown names are rejected.

    Family parameters apply to their family only (sending `a` with `kappa` is a 422) and take
    one value for every point or a list with one value per input point (an open curve's two
    end points own no segment, so their values are not used).
    """

    model_config = STRICT

    a: Number | list[Number] | None = Field(
        None,
        description="εκ-curves: the shape parameter per point. `epsilon`: [2/3, 1), default 2/3 "
        "(the κ-curve); `epsilon-trig`: [1/2, 1), default 0.75. Larger a raises |κ| at the point.",
    )
    weights: WeightRule | list[PositiveNumber] | None = Field(
        None,
        description="`rational`: a weight rule (default `clamped`, eq. 6.8; `unit` is the κ-curve; "
        "`half-angle`, `min-eccentricity` reproduce circles) or one positive weight per point.",
    )
    tension: PositiveNumber | list[PositiveNumber] | None = Field(
        None,
        description="`rational` with `clamped` weights: the tension μ per point (default 1). Where the "
        "rule's weights give no curve with its |κ| maxima at the points, the fit raises every point's "
        "tension by one factor and reports it in `diagnostics.tension_scale`.",
    )
    tangents: list[Number | None] | None = Field(
        None,
        description="`hermite`: one tangent per point, the angle of the direction of travel in radians "
        "(atan2(dy, dx) in your coordinates), or null for the κ-curve's; null at an open curve's ends.",
    )
    curvatures: list[PositiveNumber | None] | None = Field(
        None,
        description="`hermite`: one curvature magnitude per point (1 / your units; the turn keeps the "
        "κ-curve's side), or null for the κ-curve's; null at an open curve's ends.",
    )
    corners: list[bool] | None = Field(
        None,
        description="Every family: one flag per input point; `true` makes the point sharp (a corner, "
        "G0): the curve restarts there and the pieces between corners are fitted as open curves.",
    )

    tolerance: Annotated[float, Field(gt=0, lt=1e-3, allow_inf_nan=False)] = Field(
        1e-12, description="Convergence threshold on the change of c, λ, t per step (unit box)."
    )
    max_iterations: Annotated[int, Field(ge=1, le=20_000)] = Field(
        5000,
        description=(
            "Cap on plain plus Newton steps of one solve attempt; reaching it is reported in diagnostics "
            "(automatic rational weights may retry at raised tensions; diagnostics.iterations counts "
            "every attempt)."
        ),
    )
    method: Literal["newton", "plain"] = Field(
        "newton",
        description="`newton` (exact, default) or `plain` (the paper's Algorithm 1, for comparison).",
    )
    samples: Annotated[int, Field(ge=4, le=256)] = Field(
        64, description="Samples of |κ| per segment for the diagnostics."
    )


class StateIn(BaseModel):
    """Warm-start state from a previous response's `state`."""

    model_config = STRICT

    version: Literal[1] = 1
    closed: bool
    controls: list[Point]
    ratios: list[Number]
    parameters: list[Number]


class CurveRequest(BaseModel):
    """Body of `POST /v1/curves`."""

    model_config = STRICT

    points: list[Point] = Field(description="Input points [x, y], in order; y down or up, as you like.")
    closed: bool = Field(False, description="Closed curve (one segment per point) or open.")
    family: str = Field(
        "kappa",
        description="Curve family: `kappa` (quadratic κ-curves), `rational` (rational quadratic, "
        "reproduces circles), `epsilon` (εκ-curves, cubic Bernstein), `epsilon-trig` (εκ-curves, "
        "generalized trigonometric basis), `hermite` (cubic, per-point tangent and curvature).",
    )
    options: CurveOptions = Field(default_factory=CurveOptions)
    state: StateIn | None = Field(None, description="Warm start (send back the last response's `state`).")
    output: Literal["native", "cubic"] = Field(
        "native",
        description="`native`: each family's own segments; `cubic`: cubic Béziers only (exact for "
        "κ and εκ cubics, within a reported `diagnostics.cubic_error` for rational and trig).",
    )

    @field_validator("family")
    @classmethod
    def _known_family(cls, v: str) -> str:
        if v in FAMILIES:
            return v
        if v in PLANNED_FAMILIES:
            raise ValueError(f"family {v!r} is not available yet; available: {list(FAMILIES)}")
        raise ValueError(f"unknown family {v!r}; available: {list(FAMILIES)}")

    def to_solver(self) -> dict[str, Any]:
        """Keyword arguments of :func:`solver.fit`."""
        return {
            "points": self.points,
            "closed": self.closed,
            "family": self.family,
            "state": self.state.model_dump() if self.state is not None else None,
            "output": self.output,
            **self.options.model_dump(exclude_none=True),
        }


# ---- responses (documentation models: the route returns the solver's JSON directly) ----


class SegmentOut(BaseModel):
    """One segment: a Bézier curve, or a rational / trigonometric segment with its parameter."""

    type: Literal["quadratic", "cubic", "rational", "trig", "line"]
    points: list[list[float]] = Field(
        description="Control points: a line has its two ends, quadratic/rational/trig segments "
        "(Q0, c, Q2), cubics four points."
    )
    weight: float | None = Field(None, description="`rational`: the weight w of c (standard form).")
    segment: int | None = Field(
        None, description="With `output: cubic`: the native segment this cubic comes from."
    )
    a: float | None = Field(
        None, description="`trig`: the basis parameter a of eq. 17; `cubic` of `epsilon`: the εκ a."
    )


class SvgOut(BaseModel):
    """The curve as SVG."""

    path: str = Field(description="Path data with absolute commands (M, L, Q, C, A, Z).")
    document: str = Field(description="A standalone SVG document drawing the curve.")
    max_error: float = Field(
        description="Largest distance (your units) between the path and the exact segments: 0 for κ, εκ "
        "cubics and rational w <= 1 (Q and exact A arcs); trig and rational w > 1 are cubics within "
        "1e-6 of the curve's size."
    )


class PeakOut(BaseModel):
    """A local maximum of |κ| found by sampling the returned curve."""

    u: float = Field(description="Global parameter: segment index + local t.")
    location: list[float]
    curvature: float
    point: int | None = Field(description="Input point index the peak sits on, or null.")
    distance: float = Field(description="Distance to the nearest input point / bounding-box diagonal.")


class JoinOut(BaseModel):
    """Continuity measured at one join."""

    index: int = Field(description="Join between segment `index` and the next.")
    location: list[float]
    g1_angle: float = Field(description="Tangent angle jump, radians.")
    curvature_before: float
    curvature_after: float
    mismatch: float = Field(description="Relative |κ| mismatch.")
    inflection: bool
    straight: bool = Field(description="One side is straight (collinear input): G1 only.")
    corner: bool = Field(False, description="A corner point (G0): not counted in the G1/G2 maxima.")


class PointReportOut(BaseModel):
    """What the curve does at one input point."""

    index: int
    segment: int
    t: float
    curvature: float = Field(description="Signed curvature: positive turns counter-clockwise with y up.")
    error: float = Field(description="Distance from the curve at t to the point.")
    local_max: bool
    boundary: bool = Field(description="t is at 0 or 1: a boundary solution (the point sits on a join).")
    merged_into: int | None


class DiagnosticsOut(BaseModel):
    """How the solve went and what the returned curve satisfies, measured on it."""

    converged: bool
    status: Literal["converged", "max-iterations", "stalled", "non-finite", "curvature-minimum", "unreachable"] = Field(
        description="`max-iterations`: out of steps (raise `max_iterations` or use fewer points); `stalled`: stopped "
        "earlier at a fixed point of the plain iteration that is no solution, every Newton attempt from it failed; "
        "`curvature-minimum`: the conditions hold but some point sits at a minimum of |κ|; `unreachable`: a hermite "
        "span cannot meet its overrides; `non-finite`: the solve broke down (the start is returned). Only "
        "`converged` has `converged: true`; `notes` say what happened."
    )
    iterations: int
    plain_iterations: int
    newton_iterations: int
    residuals: dict[str, float] = Field(
        description="interpolation, vertex, curvature (unit box); `hermite` adds its largest span residual."
    )
    max_interpolation_error: float
    max_interpolation_error_relative: float
    max_g1_angle: float
    max_curvature_mismatch: float
    inflections: list[int]
    straight_joins: list[int]
    boundary_points: list[int]
    peaks: list[PeakOut]
    off_point_peaks: list[PeakOut]
    joins: list[JoinOut]
    points: list[PointReportOut]
    merged: list[int]
    warm_start: str
    straight: bool = Field(
        description="The points lie within 1e-7 of the bounding-box diagonal of one line (the solver's "
        "collinear tolerance): the curve is straight, through the first and last point and within that "
        "distance of the others (a note gives it); closer to a line float64 cannot place a κ-curve's "
        "curvature maxima."
    )
    notes: list[str] = Field(
        description="What the numbers above do not say: merged points, boundary solutions, off-point "
        "maxima, a solve that stopped at the rounding floor of nearly straight segments, and the like."
    )
    cubic_error: float | None = Field(None, description="With `output: cubic`: largest approximation error.")
    corners: list[int] = Field(default_factory=list, description="Input points made corners.")
    tension_scale: float = Field(
        1.0,
        description="`rational` with automatic weights: the factor the tension μ was raised by at every "
        "point because the rule's own weights gave no curve with its |κ| maxima at the points (1: not "
        "raised; see `notes`).",
    )


class StateOut(BaseModel):
    """Warm-start state to send back with the next request."""

    version: Literal[1]
    closed: bool
    controls: list[list[float]]
    ratios: list[float]
    parameters: list[float]


class CurveResponse(BaseModel):
    """Body of a successful `POST /v1/curves`."""

    family: str
    closed: bool
    segments: list[SegmentOut]
    svg: SvgOut
    diagnostics: DiagnosticsOut
    state: StateOut | None


class ProblemOut(BaseModel):
    """RFC 9457 problem details, with kcurve's extension members."""

    model_config = ConfigDict(extra="allow")

    type: str
    title: str
    status: int
    detail: str
    instance: str | None = None
    errors: list[dict[str, str]] | None = Field(
        None, description="Field errors: JSON `pointer` and `detail`."
    )
    indices: list[int] | None = None
    limit: float | None = None
    actual: float | None = None
    field: str | None = None
    retry_after: int | None = None


class Health(BaseModel):
    """Liveness or readiness."""

    status: Literal["ok", "ready", "starting"]


#: Documented problem responses, by status, shared by the routes (for the OpenAPI document).
PROBLEMS: dict[int | str, dict[str, Any]] = {
    code: {"model": ProblemOut, "content": {"application/problem+json": {}}, "description": desc}
    for code, desc in {
        400: "Malformed JSON.",
        413: "Body larger than `KCURVE_MAX_BODY_BYTES`, more points than `KCURVE_MAX_POINTS`, or an image "
        "of more pixels than `KCURVE_MAX_IMAGE_PIXELS` (read from its header, before decoding), or of more "
        "ink components or traced paths (outlines, holes, centrelines) than `KCURVE_MAX_PATHS`.",
        408: "The body did not arrive within `KCURVE_BODY_TIMEOUT` seconds of the headers.",
        415: "The body is not of a media type the endpoint takes (JSON; for `/v1/vectorize` an image or "
        "multipart form), or an image format or sample type it does not decode.",
        422: "Invalid field (named by `errors[].pointer`), unknown option or family, degenerate input, "
        "truncated or corrupt image.",
        503: "Saturated (`saturated`): every solve slot and queue place is taken; or the worker process "
        "running the request died (`worker-lost`; a replacement starts). See `Retry-After`.",
        504: "The solve took longer than `KCURVE_REQUEST_TIMEOUT` seconds (a worker process still running "
        "it is stopped and replaced).",
    }.items()
}


# ---------------------------------------------------------------------------------------------
# POST /v1/vectorize

VectorizeMode = Literal["outline", "centerline", "auto"]


class VectorizeQuery(BaseModel):
    """Options of ``POST /v1/vectorize``, as query parameters (or multipart form fields)."""

    model_config = ConfigDict(extra="forbid")

    mode: VectorizeMode = Field(
        "auto",
        description="`outline`: fill boundaries (holes kept); `centerline`: stroke centrelines; "
        "`auto`: per connected component, centreline if its width is even and at most 8% of its size "
        "(measured on its skeleton; a thick component first on a reduced copy; where its full skeleton would "
        "take seconds and the copy finds an outline, the copy decides, and its paths' notes say so).",
    )
    threshold: int | None = Field(
        None, ge=1, le=255,
        description="Ink is gray < threshold (8-bit; with `ink: light`, gray >= threshold); omitted: Otsu's threshold.",
    )  # fmt: skip
    ink: Literal["dark", "light", "auto"] = Field(
        "dark",
        description="`dark`: ink darker than the ground (sketches, scans); `light`: lighter (chalk, negatives, "
        "dark-mode screenshots), traced as the inverted image, and the SVG draws it white on a black "
        "ground; `auto`: light when more than half of the image's border pixels would be dark ink (the "
        "border shows the ground). Transparent pixels are ground: white for dark ink, black for light "
        "(a white logo on transparency), and with `auto` the opposite of the opaque pixels' mean gray. "
        "The answer's `image.ink` says which was used.",
    )
    flatten: bool = Field(
        False,
        description="Even out the ground's brightness before the threshold (a photographed page or "
        "whiteboard, lit unevenly): the ground is estimated everywhere by a grayscale closing with a square "
        "1/16 of the image's longer side (at least 15 px), box-blurred, and divided out, so that one "
        "threshold (Otsu's, or `threshold`, then of the flattened image) separates ink from ground across "
        "the image. Ink wider than that square (a filled shape) is divided by itself (a gray fill turns "
        "white; solid black stays): for line art, text and sketches. `ink: auto` looks at the border as "
        "sent, before flattening: a photo whose border is mostly in shadow is taken for light ink; send "
        "`ink: dark` with such photos.",
    )
    speckle: int = Field(
        4, ge=0, le=100_000, description="Ink specks and holes smaller than this (px²) are removed."
    )
    smoothing: float = Field(
        0.33, ge=0.05, le=2.0, allow_inf_nan=False,
        description="Detection scale for salient points, relative to the stroke width measured from the "
        "distance transform (the scale is kept within 1.5–4 px).",
    )  # fmt: skip
    corner_sensitivity: float = Field(
        0.5, ge=0.0, le=1.0, allow_inf_nan=False,
        description="0: only turns sharper than 100° are corners; 1: turns over 10° are (linear between; 0.5: 55°).",
    )  # fmt: skip
    detector: Literal["classical", "learned"] = Field(
        "classical",
        description="Salient-point detector: `classical` (scale-space curvature and an integrated-turn test) "
        "or `learned` (a small MLP over the same features, run with onnxruntime; shipped in the image; its "
        "corners pass the same `corner_sensitivity` turn).",
    )
    family: Literal["kappa", "epsilon", "epsilon-trig", "rational"] = Field(
        "kappa",
        description="Curve family fitted through the salient points, with its default parameters "
        "(`epsilon` at a = 2/3 is the κ-curve as cubic segments); "
        f"`rational`: the clamped weight rule at tension {RATIONAL_TENSION:g} (at the rule's own tension 1 traced outlines "
        "solve slowly; see the README).",
    )
    tolerance: float = Field(
        1.0, ge=0.1, le=50.0, allow_inf_nan=False,
        description="Largest distance (px) of the traced boundary from the fitted curve: where it strays "
        "further, a point is inserted and the path refitted (corner zones excepted). Bounded in time: past "
        "`KCURVE_FIT_BUDGET` seconds into the request (`x-kcurve-limits.fit_budget_seconds`) no more "
        "points are inserted; the answer's `fit_stopped` then says so, and each path's `within_tolerance` "
        "whether it holds.",
    )  # fmt: skip
    width_tolerance: float = Field(
        0.2, ge=0.0, le=10.0, allow_inf_nan=False,
        description="Thin ink: each path's tolerance is at most this × its width (an outline: its ink "
        "component's, the diameter of the widest circle inside it less 0.5 px, at most 10 px, in every mode; "
        "a centreline: its stroke's measured width), so that a 2 px stroke is fitted within 0.4 px instead of "
        "half its width, but never below 0.1 px (the least `tolerance`); 0: `tolerance` alone. Each path's "
        "`diagnostics.tolerance` is the one it was fitted to. (Outlines of thin ink are also smoothed less "
        "before the fit: at most 0.2 × the width.)",
    )  # fmt: skip
    simplify: bool = Field(
        False,
        description="After the fit is within tolerance, drop points (least sharp first) while it stays "
        "within tolerance and its mean distance within 0.28 x tolerance; with the kappa family the "
        "points' positions are then polished by least squares (each kept within 0.95 x tolerance of "
        "the trace), and dropping and polishing repeat while the polish frees more points. Up to "
        "~40% fewer segments (the reference samples: 0-37%) at a mean distance within 0.28 x "
        "tolerance, 1-11 times slower (0.02-0.32 s on the reference samples). Bounded in time: past "
        "`KCURVE_SIMPLIFY_BUDGET` seconds into the request (`x-kcurve-limits.simplify_budget_seconds`, "
        "read before every 16 removal trials) no more points are tried; the answer's `simplify_stopped` "
        "then says the rest were returned as fitted.",
    )


class VectorPoint(BaseModel):
    """A salient point that became an input point of the fitted curve."""

    index: int = Field(description="Sample index on the trace.")
    position: list[float] = Field(description="[x, y] in image pixels (x right, y down, pixel edges).")
    kind: Literal["corner", "curvature-max", "endpoint", "junction"]
    score: float = Field(description="Detector score in [0, 1] (0 for points inserted for fidelity).")
    inserted: bool = Field(description="Inserted by the fidelity loop, not by the detector.")
    curvature_peak: bool | None = Field(
        None,
        description="Whether the fitted curve's |curvature| has a local maximum at this point (its "
        "parameter lies inside its segment). False for a boundary solution: the curve passes through "
        "the point at a segment end, where it is flattest or inflects (mostly points inserted for "
        "fidelity on flat or S-shaped stretches). Null for corners and the ends of open paths.",
    )


class VectorPathDiagnostics(BaseModel):
    """The fit of one path, measured on the returned segments against the trace.

    Distances to the trace and G1/G2 at joins are measured on the returned segments; the
    solver's status, iterations and residuals are its own. The per-point curvature report of
    `/v1/curves` is not repeated here: send the points' positions there for it.
    """

    status: str = Field(
        description="The worst of its pieces' final solves, in the order converged, curvature-minimum, "
        "max-iterations, stalled, non-finite (each as `/v1/curves` `diagnostics.status` means it)."
    )
    converged: bool
    iterations: int = Field(
        description="Solver steps (plain and Newton) of every fit made for this path: the refinement's refits "
        "and nudges, its final polish (κ) or nudges, `simplify`'s trials and polish, and the final fits of its "
        "pieces."
    )
    rounds: int = Field(description="Fits until every span was within tolerance (or the round limit).")
    max_error: float = Field(description="Largest distance (px) from a trace sample to the curve.")
    mean_error: float = Field(description="Mean distance (px) from the trace samples to the curve.")
    tolerance: float = Field(
        description="The tolerance (px) this path was fitted to: `tolerance`, at most `width_tolerance` × its width."
    )
    within_tolerance: bool = Field(
        description="Every trace sample outside the corner zones is within this path's `tolerance` (above) of "
        "the curve. A corner zone is the trace within 3 px of a corner (centrelines: 0.6 × the stroke width if "
        "more), where the trace is rounded and the curve is not; on outlines at most the width of their ink "
        "(as `width_tolerance` measures it). `max_error` counts the zones too. An outline's corner that the "
        "image itself rounds (its trace passes the sides' meeting point farther than the trace's smoothing and "
        "the edge's measured blur would round a sharp corner, by more than 0.3 × `tolerance`, at least 0.25 px) is fitted as a "
        "curvature maximum instead, without a zone, and a note says so."
    )
    points_without_peak: int = Field(
        0,
        description="Points whose curvature_peak is false (the curve passes them without a |curvature| maximum).",
    )
    svg_error: float = Field(
        0.0,
        description="Largest distance (px) between the path's SVG cubics and the fitted segments they stand "
        "for: 0 where the SVG is exact (lines, quadratics, cubics, rational arcs); trigonometric segments "
        "and rational ones with weights above 1 are written within 0.05 × tolerance.",
    )
    max_interpolation_error: float
    max_g1_angle: float
    max_curvature_mismatch: float
    trace_samples: int
    simplify_stopped: bool = Field(
        False, description="`simplify` reached its time budget on this path before it had tried every point."
    )
    fit_stopped: bool = Field(
        False,
        description="The fit reached its time budget on this path before every span was within tolerance: "
        "no more points were inserted (`within_tolerance` and `max_error` say how close it is).",
    )
    notes: list[str]


class VectorPath(BaseModel):
    """One traced and fitted path."""

    kind: Literal["outline", "centerline"]
    closed: bool
    hole: bool | None = Field(None, description="Outlines: an inner boundary (a hole).")
    width: float | None = Field(None, description="Centrelines: the measured stroke width, px.")
    component: int = Field(description="Connected ink component the path belongs to.")
    points: list[VectorPoint]
    segments: list[dict[str, Any]] = Field(description="Segments as in `/v1/curves`, in image pixels.")
    path: str = Field(description="SVG path data of this path.")
    diagnostics: VectorPathDiagnostics


class VectorizeResponse(BaseModel):
    """Paths, an SVG document in image coordinates, and per-stage timings (ms)."""

    image: dict[str, Any] = Field(
        description="width, height, format, mode, ink (`dark` or `light`: as used), threshold (as used: ink "
        "is gray < threshold, or >= for light ink), binary."
    )
    paths: list[VectorPath]
    junctions: list[dict[str, Any]] = Field(description="Junction points centrelines pass through.")
    failed: list[dict[str, Any]] = Field(
        description="Traces no curve could be fitted to (named, never dropped silently)."
    )
    segments: int
    simplify_stopped: bool = Field(
        False,
        description="`simplify` reached its time budget (`x-kcurve-limits.simplify_budget_seconds`) before "
        "it had tried every point: the paths (or pieces) it had not finished keep the points they were "
        "fitted with, still within tolerance; their diagnostics say so too.",
    )
    fit_stopped: bool = Field(
        False,
        description="The fit reached its time budget (`x-kcurve-limits.fit_budget_seconds`) before every "
        "path was within tolerance: the paths it had not finished are returned fitted through the points "
        "they had (some may stray beyond the tolerance: see each path's `within_tolerance`); their "
        "diagnostics say so too.",
    )
    svg: str = Field(
        description="SVG document: outlines filled even-odd, centrelines stroked with their width."
    )
    timings: dict[str, float] = Field(
        description="Milliseconds per stage: decode, binarize, classify, trace, fit, export. In auto mode on more than one core a thick component is thinned beside the trace and fit: its wait, if any, counts in fit."
    )
