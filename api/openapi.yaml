# The kcurve API contract (OpenAPI 3.1). Generated from the app by scripts/export_openapi.py;
# tests/test_contract.py proves the served schema equals this file.
openapi: 3.1.0
info:
  title: kcurve
  summary: Curve fitting with curvature maxima exactly at the input points.
  description: 'kcurve fits κ-curves: piecewise quadratic Béziers through the input points whose local

    maxima of curvature magnitude lie exactly at those points, G2 except at inflections.

    Every response carries diagnostics measured on the returned curve. Errors are RFC 9457

    problem details (`application/problem+json`) naming the field at fault.

    '
  version: 0.1.0
paths:
  /v1/curves:
    post:
      tags:
      - curves
      summary: Fit a κ-curve through points
      description: Fit the curve and return its segments, SVG, diagnostics and warm-start state.
      operationId: fit_curve_v1_curves_post
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/CurveRequest'
        required: true
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/CurveResponse'
        '400':
          description: Malformed JSON.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
        '413':
          description: Body larger than `KCURVE_MAX_BODY_BYTES`, more points than `KCURVE_MAX_POINTS`,
            or an image of more pixels than `KCURVE_MAX_IMAGE_PIXELS` (read from its header, before decoding),
            or of more ink components or traced paths (outlines, holes, centrelines) than `KCURVE_MAX_PATHS`.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
        '408':
          description: The body did not arrive within `KCURVE_BODY_TIMEOUT` seconds of the headers.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
        '415':
          description: The body is not of a media type the endpoint takes (JSON; for `/v1/vectorize` an
            image or multipart form), or an image format or sample type it does not decode.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
        '422':
          description: Invalid field (named by `errors[].pointer`), unknown option or family, degenerate
            input, truncated or corrupt image.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
        '503':
          description: 'Saturated (`saturated`): every solve slot and queue place is taken; or the worker
            process running the request died (`worker-lost`; a replacement starts). See `Retry-After`.'
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
        '504':
          description: The solve took longer than `KCURVE_REQUEST_TIMEOUT` seconds (a worker process still
            running it is stopped and replaced).
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
  /v1/vectorize:
    post:
      tags:
      - vectorize
      summary: Trace a raster sketch and fit κ-curves through its salient points
      description: Decode (limits checked on the header first), trace, detect salient points, fit, export.
      operationId: vectorize_image_v1_vectorize_post
      parameters:
      - name: mode
        in: query
        required: false
        schema:
          enum:
          - outline
          - centerline
          - auto
          type: string
          description: '`outline`: fill boundaries (holes kept); `centerline`: stroke centrelines; `auto`:
            per connected component, centreline if its width is even and at most 8% of its size (measured
            on its skeleton; a thick component first on a reduced copy; where its full skeleton would
            take seconds and the copy finds an outline, the copy decides, and its paths'' notes say so).'
          default: auto
          title: Mode
        description: '`outline`: fill boundaries (holes kept); `centerline`: stroke centrelines; `auto`:
          per connected component, centreline if its width is even and at most 8% of its size (measured
          on its skeleton; a thick component first on a reduced copy; where its full skeleton would take
          seconds and the copy finds an outline, the copy decides, and its paths'' notes say so).'
      - name: threshold
        in: query
        required: false
        schema:
          anyOf:
          - type: integer
            maximum: 255
            minimum: 1
          - type: 'null'
          description: 'Ink is gray < threshold (8-bit; with `ink: light`, gray >= threshold); omitted:
            Otsu''s threshold.'
          title: Threshold
        description: 'Ink is gray < threshold (8-bit; with `ink: light`, gray >= threshold); omitted:
          Otsu''s threshold.'
      - name: ink
        in: query
        required: false
        schema:
          enum:
          - dark
          - light
          - auto
          type: string
          description: '`dark`: ink darker than the ground (sketches, scans); `light`: lighter (chalk,
            negatives, dark-mode screenshots), traced as the inverted image, and the SVG draws it white
            on a black ground; `auto`: light when more than half of the image''s border pixels would be
            dark ink (the border shows the ground). Transparent pixels are ground: white for dark ink,
            black for light (a white logo on transparency), and with `auto` the opposite of the opaque
            pixels'' mean gray. The answer''s `image.ink` says which was used.'
          default: dark
          title: Ink
        description: '`dark`: ink darker than the ground (sketches, scans); `light`: lighter (chalk, negatives,
          dark-mode screenshots), traced as the inverted image, and the SVG draws it white on a black
          ground; `auto`: light when more than half of the image''s border pixels would be dark ink (the
          border shows the ground). Transparent pixels are ground: white for dark ink, black for light
          (a white logo on transparency), and with `auto` the opposite of the opaque pixels'' mean gray.
          The answer''s `image.ink` says which was used.'
      - name: flatten
        in: query
        required: false
        schema:
          type: boolean
          description: 'Even out the ground''s brightness before the threshold (a photographed page or
            whiteboard, lit unevenly): the ground is estimated everywhere by a grayscale closing with
            a square 1/16 of the image''s longer side (at least 15 px), box-blurred, and divided out,
            so that one threshold (Otsu''s, or `threshold`, then of the flattened image) separates ink
            from ground across the image. Ink wider than that square (a filled shape) is divided by itself
            (a gray fill turns white; solid black stays): for line art, text and sketches. `ink: auto`
            looks at the border as sent, before flattening: a photo whose border is mostly in shadow is
            taken for light ink; send `ink: dark` with such photos.'
          default: false
          title: Flatten
        description: 'Even out the ground''s brightness before the threshold (a photographed page or whiteboard,
          lit unevenly): the ground is estimated everywhere by a grayscale closing with a square 1/16
          of the image''s longer side (at least 15 px), box-blurred, and divided out, so that one threshold
          (Otsu''s, or `threshold`, then of the flattened image) separates ink from ground across the
          image. Ink wider than that square (a filled shape) is divided by itself (a gray fill turns white;
          solid black stays): for line art, text and sketches. `ink: auto` looks at the border as sent,
          before flattening: a photo whose border is mostly in shadow is taken for light ink; send `ink:
          dark` with such photos.'
      - name: speckle
        in: query
        required: false
        schema:
          type: integer
          maximum: 100000
          minimum: 0
          description: Ink specks and holes smaller than this (px²) are removed.
          default: 4
          title: Speckle
        description: Ink specks and holes smaller than this (px²) are removed.
      - name: smoothing
        in: query
        required: false
        schema:
          type: number
          maximum: 2.0
          minimum: 0.05
          description: Detection scale for salient points, relative to the stroke width measured from
            the distance transform (the scale is kept within 1.5–4 px).
          default: 0.33
          title: Smoothing
        description: Detection scale for salient points, relative to the stroke width measured from the
          distance transform (the scale is kept within 1.5–4 px).
      - name: corner_sensitivity
        in: query
        required: false
        schema:
          type: number
          maximum: 1.0
          minimum: 0.0
          description: '0: only turns sharper than 100° are corners; 1: turns over 10° are (linear between;
            0.5: 55°).'
          default: 0.5
          title: Corner Sensitivity
        description: '0: only turns sharper than 100° are corners; 1: turns over 10° are (linear between;
          0.5: 55°).'
      - name: detector
        in: query
        required: false
        schema:
          enum:
          - classical
          - learned
          type: string
          description: 'Salient-point detector: `classical` (scale-space curvature and an integrated-turn
            test) or `learned` (a small MLP over the same features, run with onnxruntime; shipped in the
            image; its corners pass the same `corner_sensitivity` turn).'
          default: classical
          title: Detector
        description: 'Salient-point detector: `classical` (scale-space curvature and an integrated-turn
          test) or `learned` (a small MLP over the same features, run with onnxruntime; shipped in the
          image; its corners pass the same `corner_sensitivity` turn).'
      - name: family
        in: query
        required: false
        schema:
          enum:
          - kappa
          - epsilon
          - epsilon-trig
          - rational
          type: string
          description: 'Curve family fitted through the salient points, with its default parameters (`epsilon`
            at a = 2/3 is the κ-curve as cubic segments); `rational`: the clamped weight rule at tension
            1.01 (at the rule''s own tension 1 traced outlines solve slowly; see the README).'
          default: kappa
          title: Family
        description: 'Curve family fitted through the salient points, with its default parameters (`epsilon`
          at a = 2/3 is the κ-curve as cubic segments); `rational`: the clamped weight rule at tension
          1.01 (at the rule''s own tension 1 traced outlines solve slowly; see the README).'
      - name: tolerance
        in: query
        required: false
        schema:
          type: number
          maximum: 50.0
          minimum: 0.1
          description: 'Largest distance (px) of the traced boundary from the fitted curve: where it strays
            further, a point is inserted and the path refitted (corner zones excepted). Bounded in time:
            past `KCURVE_FIT_BUDGET` seconds into the request (`x-kcurve-limits.fit_budget_seconds`) no
            more points are inserted; the answer''s `fit_stopped` then says so, and each path''s `within_tolerance`
            whether it holds.'
          default: 1.0
          title: Tolerance
        description: 'Largest distance (px) of the traced boundary from the fitted curve: where it strays
          further, a point is inserted and the path refitted (corner zones excepted). Bounded in time:
          past `KCURVE_FIT_BUDGET` seconds into the request (`x-kcurve-limits.fit_budget_seconds`) no
          more points are inserted; the answer''s `fit_stopped` then says so, and each path''s `within_tolerance`
          whether it holds.'
      - name: width_tolerance
        in: query
        required: false
        schema:
          type: number
          maximum: 10.0
          minimum: 0.0
          description: 'Thin ink: each path''s tolerance is at most this × its width (an outline: its
            ink component''s, the diameter of the widest circle inside it less 0.5 px, at most 10 px,
            in every mode; a centreline: its stroke''s measured width), so that a 2 px stroke is fitted
            within 0.4 px instead of half its width, but never below 0.1 px (the least `tolerance`); 0:
            `tolerance` alone. Each path''s `diagnostics.tolerance` is the one it was fitted to. (Outlines
            of thin ink are also smoothed less before the fit: at most 0.2 × the width.)'
          default: 0.2
          title: Width Tolerance
        description: 'Thin ink: each path''s tolerance is at most this × its width (an outline: its ink
          component''s, the diameter of the widest circle inside it less 0.5 px, at most 10 px, in every
          mode; a centreline: its stroke''s measured width), so that a 2 px stroke is fitted within 0.4
          px instead of half its width, but never below 0.1 px (the least `tolerance`); 0: `tolerance`
          alone. Each path''s `diagnostics.tolerance` is the one it was fitted to. (Outlines of thin ink
          are also smoothed less before the fit: at most 0.2 × the width.)'
      - name: simplify
        in: query
        required: false
        schema:
          type: boolean
          description: 'After the fit is within tolerance, drop points (least sharp first) while it stays
            within tolerance and its mean distance within 0.28 x tolerance; with the kappa family the
            points'' positions are then polished by least squares (each kept within 0.95 x tolerance of
            the trace), and dropping and polishing repeat while the polish frees more points. Up to ~40%
            fewer segments (the reference samples: 0-37%) at a mean distance within 0.28 x tolerance,
            1-11 times slower (0.02-0.32 s on the reference samples). Bounded in time: past `KCURVE_SIMPLIFY_BUDGET`
            seconds into the request (`x-kcurve-limits.simplify_budget_seconds`, read before every 16
            removal trials) no more points are tried; the answer''s `simplify_stopped` then says the rest
            were returned as fitted.'
          default: false
          title: Simplify
        description: 'After the fit is within tolerance, drop points (least sharp first) while it stays
          within tolerance and its mean distance within 0.28 x tolerance; with the kappa family the points''
          positions are then polished by least squares (each kept within 0.95 x tolerance of the trace),
          and dropping and polishing repeat while the polish frees more points. Up to ~40% fewer segments
          (the reference samples: 0-37%) at a mean distance within 0.28 x tolerance, 1-11 times slower
          (0.02-0.32 s on the reference samples). Bounded in time: past `KCURVE_SIMPLIFY_BUDGET` seconds
          into the request (`x-kcurve-limits.simplify_budget_seconds`, read before every 16 removal trials)
          no more points are tried; the answer''s `simplify_stopped` then says the rest were returned
          as fitted.'
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/VectorizeResponse'
        '400':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
          description: Malformed JSON.
        '413':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
          description: Body larger than `KCURVE_MAX_BODY_BYTES`, more points than `KCURVE_MAX_POINTS`,
            or an image of more pixels than `KCURVE_MAX_IMAGE_PIXELS` (read from its header, before decoding),
            or of more ink components or traced paths (outlines, holes, centrelines) than `KCURVE_MAX_PATHS`.
        '408':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
          description: The body did not arrive within `KCURVE_BODY_TIMEOUT` seconds of the headers.
        '415':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
          description: The body is not of a media type the endpoint takes (JSON; for `/v1/vectorize` an
            image or multipart form), or an image format or sample type it does not decode.
        '422':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
          description: Invalid field (named by `errors[].pointer`), unknown option or family, degenerate
            input, truncated or corrupt image.
        '503':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
          description: 'Saturated (`saturated`): every solve slot and queue place is taken; or the worker
            process running the request died (`worker-lost`; a replacement starts). See `Retry-After`.'
        '504':
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
          description: The solve took longer than `KCURVE_REQUEST_TIMEOUT` seconds (a worker process still
            running it is stopped and replaced).
      requestBody:
        required: true
        description: 'The image: a multipart form with the file in `image` (option fields may ride along
          and override the query), or the raw image bytes with an `image/*` content type.'
        content:
          multipart/form-data:
            schema:
              type: object
              required:
              - image
              properties:
                image:
                  type: string
                  format: binary
                mode:
                  type: string
                  description: Same as the `mode` query parameter.
                threshold:
                  type: string
                  description: Same as the `threshold` query parameter.
                ink:
                  type: string
                  description: Same as the `ink` query parameter.
                flatten:
                  type: string
                  description: Same as the `flatten` query parameter.
                speckle:
                  type: string
                  description: Same as the `speckle` query parameter.
                smoothing:
                  type: string
                  description: Same as the `smoothing` query parameter.
                corner_sensitivity:
                  type: string
                  description: Same as the `corner_sensitivity` query parameter.
                detector:
                  type: string
                  description: Same as the `detector` query parameter.
                family:
                  type: string
                  description: Same as the `family` query parameter.
                tolerance:
                  type: string
                  description: Same as the `tolerance` query parameter.
                width_tolerance:
                  type: string
                  description: Same as the `width_tolerance` query parameter.
                simplify:
                  type: string
                  description: Same as the `simplify` query parameter.
          image/png:
            schema:
              type: string
              format: binary
          image/jpeg:
            schema:
              type: string
              format: binary
          image/webp:
            schema:
              type: string
              format: binary
          image/bmp:
            schema:
              type: string
              format: binary
          image/tiff:
            schema:
              type: string
              format: binary
          application/octet-stream:
            schema:
              type: string
              format: binary
  /v1/batch:
    post:
      tags:
      - batch
      summary: Many curve or vectorize items as NDJSON, streamed back as they finish
      description: Validate the line count, then run every item and stream one result line per item.
      operationId: batch_v1_batch_post
      requestBody:
        description: 'One JSON object per line: `{"id": ..., "curves": {...}}` (a `/v1/curves` body) or
          `{"id": ..., "vectorize": {"image": "<base64>", "options": {...}}}` (`/v1/vectorize` options).
          At most `KCURVE_MAX_BATCH_ITEMS` lines.'
        content:
          application/x-ndjson:
            schema: {}
        required: true
      responses:
        '200':
          description: 'One JSON object per line: `{"id", "result"}` or `{"id", "problem"}`.'
          content:
            application/x-ndjson:
              schema:
                type: string
        '400':
          description: Malformed JSON.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
        '413':
          description: Body larger than `KCURVE_MAX_BODY_BYTES`, more points than `KCURVE_MAX_POINTS`,
            or an image of more pixels than `KCURVE_MAX_IMAGE_PIXELS` (read from its header, before decoding),
            or of more ink components or traced paths (outlines, holes, centrelines) than `KCURVE_MAX_PATHS`.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
        '415':
          description: The body is not of a media type the endpoint takes (JSON; for `/v1/vectorize` an
            image or multipart form), or an image format or sample type it does not decode.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
  /healthz:
    get:
      tags:
      - health
      summary: 'Liveness: the process serves requests'
      description: Always ``ok`` while the event loop runs.
      operationId: healthz_healthz_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
  /readyz:
    get:
      tags:
      - health
      summary: 'Readiness: the solver is compiled and warmed up'
      description: '``ready`` once the start-up warm-up solve has finished, else 503 ``not-ready``.'
      operationId: readyz_readyz_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
        '503':
          description: 'Saturated (`saturated`): every solve slot and queue place is taken; or the worker
            process running the request died (`worker-lost`; a replacement starts). See `Retry-After`.'
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemOut'
  /metrics:
    get:
      tags:
      - health
      summary: Prometheus metrics of this process
      description: 'Prometheus text exposition of this process''s metrics.


        Requests by route and status, latency histograms, solve iterations and unconverged

        solves, vectorize stage times, solve-pool occupancy and rejections.'
      operationId: metrics_metrics_get
      responses:
        '200':
          description: Prometheus text exposition (requests, latency, solves, vectorize stages, pool).
          content:
            text/plain:
              schema:
                type: string
components:
  schemas:
    CurveOptions:
      properties:
        a:
          anyOf:
          - type: number
          - items:
              type: number
            type: array
            maxItems: 10000
          - type: 'null'
          title: A
          description: 'εκ-curves: the shape parameter per point. `epsilon`: [2/3, 1), default 2/3 (the
            κ-curve); `epsilon-trig`: [1/2, 1), default 0.75. Larger a raises |κ| at the point.'
        weights:
          anyOf:
          - type: string
            enum:
            - unit
            - half-angle
            - min-eccentricity
            - clamped
          - items:
              type: number
              exclusiveMinimum: 0.0
            type: array
            maxItems: 10000
          - type: 'null'
          title: Weights
          description: '`rational`: a weight rule (default `clamped`, eq. 6.8; `unit` is the κ-curve;
            `half-angle`, `min-eccentricity` reproduce circles) or one positive weight per point.'
        tension:
          anyOf:
          - type: number
            exclusiveMinimum: 0.0
          - items:
              type: number
              exclusiveMinimum: 0.0
            type: array
            maxItems: 10000
          - type: 'null'
          title: Tension
          description: '`rational` with `clamped` weights: the tension μ per point (default 1). Where
            the rule''s weights give no curve with its |κ| maxima at the points, the fit raises every
            point''s tension by one factor and reports it in `diagnostics.tension_scale`.'
        tangents:
          anyOf:
          - items:
              anyOf:
              - type: number
              - type: 'null'
            type: array
            maxItems: 10000
          - type: 'null'
          title: Tangents
          description: '`hermite`: one tangent per point, the angle of the direction of travel in radians
            (atan2(dy, dx) in your coordinates), or null for the κ-curve''s; null at an open curve''s
            ends.'
        curvatures:
          anyOf:
          - items:
              anyOf:
              - type: number
                exclusiveMinimum: 0.0
              - type: 'null'
            type: array
            maxItems: 10000
          - type: 'null'
          title: Curvatures
          description: '`hermite`: one curvature magnitude per point (1 / your units; the turn keeps the
            κ-curve''s side), or null for the κ-curve''s; null at an open curve''s ends.'
        corners:
          anyOf:
          - items:
              type: boolean
            type: array
            maxItems: 10000
          - type: 'null'
          title: Corners
          description: 'Every family: one flag per input point; `true` makes the point sharp (a corner,
            G0): the curve restarts there and the pieces between corners are fitted as open curves.'
        tolerance:
          type: number
          exclusiveMaximum: 0.001
          exclusiveMinimum: 0.0
          title: Tolerance
          description: Convergence threshold on the change of c, λ, t per step (unit box).
          default: 1.0e-12
        max_iterations:
          type: integer
          maximum: 20000.0
          minimum: 1.0
          title: Max Iterations
          description: Cap on plain plus Newton steps of one solve attempt; reaching it is reported in
            diagnostics (automatic rational weights may retry at raised tensions; diagnostics.iterations
            counts every attempt).
          default: 5000
        method:
          type: string
          enum:
          - newton
          - plain
          title: Method
          description: '`newton` (exact, default) or `plain` (the paper''s Algorithm 1, for comparison).'
          default: newton
        samples:
          type: integer
          maximum: 256.0
          minimum: 4.0
          title: Samples
          description: Samples of |κ| per segment for the diagnostics.
          default: 64
      additionalProperties: false
      type: object
      title: CurveOptions
      description: 'Numerical options of every family, and the family parameters. Unknown names are rejected.


        Family parameters apply to their family only (sending `a` with `kappa` is a 422) and take

        one value for every point or a list with one value per input point (an open curve''s two

        end points own no segment, so their values are not used).'
    CurveRequest:
      properties:
        points:
          items:
            items:
              type: number
              maximum: 1000000000000.0
              minimum: -1000000000000.0
            type: array
            maxItems: 2
            minItems: 2
            description: '[x, y]'
          type: array
          title: Points
          description: Input points [x, y], in order; y down or up, as you like. At least 2 (open) or
            3 (closed), at most 10000 (`KCURVE_MAX_POINTS`); more is answered 413. Coordinates are finite
            and within ±1e12.
          minItems: 2
          maxItems: 10000
        closed:
          type: boolean
          title: Closed
          description: Closed curve (one segment per point) or open.
          default: false
        family:
          type: string
          title: Family
          description: 'Curve family: `kappa` (quadratic κ-curves), `rational` (rational quadratic, reproduces
            circles), `epsilon` (εκ-curves, cubic Bernstein), `epsilon-trig` (εκ-curves, generalized trigonometric
            basis), `hermite` (cubic, per-point tangent and curvature).'
          default: kappa
        options:
          $ref: '#/components/schemas/CurveOptions'
        state:
          anyOf:
          - $ref: '#/components/schemas/StateIn'
          - type: 'null'
          description: Warm start (send back the last response's `state`).
        output:
          type: string
          enum:
          - native
          - cubic
          title: Output
          description: '`native`: each family''s own segments; `cubic`: cubic Béziers only (exact for
            κ and εκ cubics, within a reported `diagnostics.cubic_error` for rational and trig).'
          default: native
      additionalProperties: false
      type: object
      required:
      - points
      title: CurveRequest
      description: Body of `POST /v1/curves`.
    CurveResponse:
      properties:
        family:
          type: string
          title: Family
        closed:
          type: boolean
          title: Closed
        segments:
          items:
            $ref: '#/components/schemas/SegmentOut'
          type: array
          title: Segments
        svg:
          $ref: '#/components/schemas/SvgOut'
        diagnostics:
          $ref: '#/components/schemas/DiagnosticsOut'
        state:
          anyOf:
          - $ref: '#/components/schemas/StateOut'
          - type: 'null'
      type: object
      required:
      - family
      - closed
      - segments
      - svg
      - diagnostics
      - state
      title: CurveResponse
      description: Body of a successful `POST /v1/curves`.
    DiagnosticsOut:
      properties:
        converged:
          type: boolean
          title: Converged
        status:
          type: string
          enum:
          - converged
          - max-iterations
          - stalled
          - non-finite
          - curvature-minimum
          - unreachable
          title: Status
          description: '`max-iterations`: out of steps (raise `max_iterations` or use fewer points); `stalled`:
            stopped earlier at a fixed point of the plain iteration that is no solution, every Newton
            attempt from it failed; `curvature-minimum`: the conditions hold but some point sits at a
            minimum of |κ|; `unreachable`: a hermite span cannot meet its overrides; `non-finite`: the
            solve broke down (the start is returned). Only `converged` has `converged: true`; `notes`
            say what happened.'
        iterations:
          type: integer
          title: Iterations
        plain_iterations:
          type: integer
          title: Plain Iterations
        newton_iterations:
          type: integer
          title: Newton Iterations
        residuals:
          additionalProperties:
            type: number
          type: object
          title: Residuals
          description: interpolation, vertex, curvature (unit box); `hermite` adds its largest span residual.
        max_interpolation_error:
          type: number
          title: Max Interpolation Error
        max_interpolation_error_relative:
          type: number
          title: Max Interpolation Error Relative
        max_g1_angle:
          type: number
          title: Max G1 Angle
        max_curvature_mismatch:
          type: number
          title: Max Curvature Mismatch
        inflections:
          items:
            type: integer
          type: array
          title: Inflections
        straight_joins:
          items:
            type: integer
          type: array
          title: Straight Joins
        boundary_points:
          items:
            type: integer
          type: array
          title: Boundary Points
        peaks:
          items:
            $ref: '#/components/schemas/PeakOut'
          type: array
          title: Peaks
        off_point_peaks:
          items:
            $ref: '#/components/schemas/PeakOut'
          type: array
          title: Off Point Peaks
        joins:
          items:
            $ref: '#/components/schemas/JoinOut'
          type: array
          title: Joins
        points:
          items:
            $ref: '#/components/schemas/PointReportOut'
          type: array
          title: Points
        merged:
          items:
            type: integer
          type: array
          title: Merged
        warm_start:
          type: string
          title: Warm Start
        straight:
          type: boolean
          title: Straight
          description: 'The points lie within 1e-7 of the bounding-box diagonal of one line (the solver''s
            collinear tolerance): the curve is straight, through the first and last point and within that
            distance of the others (a note gives it); closer to a line float64 cannot place a κ-curve''s
            curvature maxima.'
        notes:
          items:
            type: string
          type: array
          title: Notes
          description: 'What the numbers above do not say: merged points, boundary solutions, off-point
            maxima, a solve that stopped at the rounding floor of nearly straight segments, and the like.'
        cubic_error:
          anyOf:
          - type: number
          - type: 'null'
          title: Cubic Error
          description: 'With `output: cubic`: largest approximation error.'
        corners:
          items:
            type: integer
          type: array
          title: Corners
          description: Input points made corners.
        tension_scale:
          type: number
          title: Tension Scale
          description: '`rational` with automatic weights: the factor the tension μ was raised by at every
            point because the rule''s own weights gave no curve with its |κ| maxima at the points (1:
            not raised; see `notes`).'
          default: 1.0
      type: object
      required:
      - converged
      - status
      - iterations
      - plain_iterations
      - newton_iterations
      - residuals
      - max_interpolation_error
      - max_interpolation_error_relative
      - max_g1_angle
      - max_curvature_mismatch
      - inflections
      - straight_joins
      - boundary_points
      - peaks
      - off_point_peaks
      - joins
      - points
      - merged
      - warm_start
      - straight
      - notes
      title: DiagnosticsOut
      description: How the solve went and what the returned curve satisfies, measured on it.
    Health:
      properties:
        status:
          type: string
          enum:
          - ok
          - ready
          - starting
          title: Status
      type: object
      required:
      - status
      title: Health
      description: Liveness or readiness.
    JoinOut:
      properties:
        index:
          type: integer
          title: Index
          description: Join between segment `index` and the next.
        location:
          items:
            type: number
          type: array
          title: Location
        g1_angle:
          type: number
          title: G1 Angle
          description: Tangent angle jump, radians.
        curvature_before:
          type: number
          title: Curvature Before
        curvature_after:
          type: number
          title: Curvature After
        mismatch:
          type: number
          title: Mismatch
          description: Relative |κ| mismatch.
        inflection:
          type: boolean
          title: Inflection
        straight:
          type: boolean
          title: Straight
          description: 'One side is straight (collinear input): G1 only.'
        corner:
          type: boolean
          title: Corner
          description: 'A corner point (G0): not counted in the G1/G2 maxima.'
          default: false
      type: object
      required:
      - index
      - location
      - g1_angle
      - curvature_before
      - curvature_after
      - mismatch
      - inflection
      - straight
      title: JoinOut
      description: Continuity measured at one join.
    PeakOut:
      properties:
        u:
          type: number
          title: U
          description: 'Global parameter: segment index + local t.'
        location:
          items:
            type: number
          type: array
          title: Location
        curvature:
          type: number
          title: Curvature
        point:
          anyOf:
          - type: integer
          - type: 'null'
          title: Point
          description: Input point index the peak sits on, or null.
        distance:
          type: number
          title: Distance
          description: Distance to the nearest input point / bounding-box diagonal.
      type: object
      required:
      - u
      - location
      - curvature
      - point
      - distance
      title: PeakOut
      description: A local maximum of |κ| found by sampling the returned curve.
    PointReportOut:
      properties:
        index:
          type: integer
          title: Index
        segment:
          type: integer
          title: Segment
        t:
          type: number
          title: T
        curvature:
          type: number
          title: Curvature
          description: 'Signed curvature: positive turns counter-clockwise with y up.'
        error:
          type: number
          title: Error
          description: Distance from the curve at t to the point.
        local_max:
          type: boolean
          title: Local Max
        boundary:
          type: boolean
          title: Boundary
          description: 't is at 0 or 1: a boundary solution (the point sits on a join).'
        merged_into:
          anyOf:
          - type: integer
          - type: 'null'
          title: Merged Into
      type: object
      required:
      - index
      - segment
      - t
      - curvature
      - error
      - local_max
      - boundary
      - merged_into
      title: PointReportOut
      description: What the curve does at one input point.
    ProblemOut:
      properties:
        type:
          type: string
          title: Type
        title:
          type: string
          title: Title
        status:
          type: integer
          title: Status
        detail:
          type: string
          title: Detail
        instance:
          anyOf:
          - type: string
          - type: 'null'
          title: Instance
        errors:
          anyOf:
          - items:
              additionalProperties:
                type: string
              type: object
            type: array
          - type: 'null'
          title: Errors
          description: 'Field errors: JSON `pointer` and `detail`.'
        indices:
          anyOf:
          - items:
              type: integer
            type: array
          - type: 'null'
          title: Indices
        limit:
          anyOf:
          - type: number
          - type: 'null'
          title: Limit
        actual:
          anyOf:
          - type: number
          - type: 'null'
          title: Actual
        field:
          anyOf:
          - type: string
          - type: 'null'
          title: Field
        retry_after:
          anyOf:
          - type: integer
          - type: 'null'
          title: Retry After
      additionalProperties: true
      type: object
      required:
      - type
      - title
      - status
      - detail
      title: ProblemOut
      description: RFC 9457 problem details, with kcurve's extension members.
    SegmentOut:
      properties:
        type:
          type: string
          enum:
          - quadratic
          - cubic
          - rational
          - trig
          - line
          title: Type
        points:
          items:
            items:
              type: number
            type: array
          type: array
          title: Points
          description: 'Control points: a line has its two ends, quadratic/rational/trig segments (Q0,
            c, Q2), cubics four points.'
        weight:
          anyOf:
          - type: number
          - type: 'null'
          title: Weight
          description: '`rational`: the weight w of c (standard form).'
        segment:
          anyOf:
          - type: integer
          - type: 'null'
          title: Segment
          description: 'With `output: cubic`: the native segment this cubic comes from.'
        a:
          anyOf:
          - type: number
          - type: 'null'
          title: A
          description: '`trig`: the basis parameter a of eq. 17; `cubic` of `epsilon`: the εκ a.'
      type: object
      required:
      - type
      - points
      title: SegmentOut
      description: 'One segment: a Bézier curve, or a rational / trigonometric segment with its parameter.'
    StateIn:
      properties:
        version:
          type: integer
          const: 1
          title: Version
          default: 1
        closed:
          type: boolean
          title: Closed
        controls:
          items:
            items:
              type: number
              maximum: 1000000000000.0
              minimum: -1000000000000.0
            type: array
            maxItems: 2
            minItems: 2
            description: '[x, y]'
          type: array
          title: Controls
        ratios:
          items:
            type: number
          type: array
          title: Ratios
        parameters:
          items:
            type: number
          type: array
          title: Parameters
      additionalProperties: false
      type: object
      required:
      - closed
      - controls
      - ratios
      - parameters
      title: StateIn
      description: Warm-start state from a previous response's `state`.
    StateOut:
      properties:
        version:
          type: integer
          const: 1
          title: Version
        closed:
          type: boolean
          title: Closed
        controls:
          items:
            items:
              type: number
            type: array
          type: array
          title: Controls
        ratios:
          items:
            type: number
          type: array
          title: Ratios
        parameters:
          items:
            type: number
          type: array
          title: Parameters
      type: object
      required:
      - version
      - closed
      - controls
      - ratios
      - parameters
      title: StateOut
      description: Warm-start state to send back with the next request.
    SvgOut:
      properties:
        path:
          type: string
          title: Path
          description: Path data with absolute commands (M, L, Q, C, A, Z).
        document:
          type: string
          title: Document
          description: A standalone SVG document drawing the curve.
        max_error:
          type: number
          title: Max Error
          description: 'Largest distance (your units) between the path and the exact segments: 0 for κ,
            εκ cubics and rational w <= 1 (Q and exact A arcs); trig and rational w > 1 are cubics within
            1e-6 of the curve''s size.'
      type: object
      required:
      - path
      - document
      - max_error
      title: SvgOut
      description: The curve as SVG.
    VectorPath:
      properties:
        kind:
          type: string
          enum:
          - outline
          - centerline
          title: Kind
        closed:
          type: boolean
          title: Closed
        hole:
          anyOf:
          - type: boolean
          - type: 'null'
          title: Hole
          description: 'Outlines: an inner boundary (a hole).'
        width:
          anyOf:
          - type: number
          - type: 'null'
          title: Width
          description: 'Centrelines: the measured stroke width, px.'
        component:
          type: integer
          title: Component
          description: Connected ink component the path belongs to.
        points:
          items:
            $ref: '#/components/schemas/VectorPoint'
          type: array
          title: Points
        segments:
          items:
            additionalProperties: true
            type: object
          type: array
          title: Segments
          description: Segments as in `/v1/curves`, in image pixels.
        path:
          type: string
          title: Path
          description: SVG path data of this path.
        diagnostics:
          $ref: '#/components/schemas/VectorPathDiagnostics'
      type: object
      required:
      - kind
      - closed
      - component
      - points
      - segments
      - path
      - diagnostics
      title: VectorPath
      description: One traced and fitted path.
    VectorPathDiagnostics:
      properties:
        status:
          type: string
          title: Status
          description: The worst of its pieces' final solves, in the order converged, curvature-minimum,
            max-iterations, stalled, non-finite (each as `/v1/curves` `diagnostics.status` means it).
        converged:
          type: boolean
          title: Converged
        iterations:
          type: integer
          title: Iterations
          description: 'Solver steps (plain and Newton) of every fit made for this path: the refinement''s
            refits and nudges, its final polish (κ) or nudges, `simplify`''s trials and polish, and the
            final fits of its pieces.'
        rounds:
          type: integer
          title: Rounds
          description: Fits until every span was within tolerance (or the round limit).
        max_error:
          type: number
          title: Max Error
          description: Largest distance (px) from a trace sample to the curve.
        mean_error:
          type: number
          title: Mean Error
          description: Mean distance (px) from the trace samples to the curve.
        tolerance:
          type: number
          title: Tolerance
          description: 'The tolerance (px) this path was fitted to: `tolerance`, at most `width_tolerance`
            × its width.'
        within_tolerance:
          type: boolean
          title: Within Tolerance
          description: 'Every trace sample outside the corner zones is within this path''s `tolerance`
            (above) of the curve. A corner zone is the trace within 3 px of a corner (centrelines: 0.6
            × the stroke width if more), where the trace is rounded and the curve is not; on outlines
            at most the width of their ink (as `width_tolerance` measures it). `max_error` counts the
            zones too. An outline''s corner that the image itself rounds (its trace passes the sides''
            meeting point farther than the trace''s smoothing and the edge''s measured blur would round
            a sharp corner, by more than 0.3 × `tolerance`, at least 0.25 px) is fitted as a curvature
            maximum instead, without a zone, and a note says so.'
        points_without_peak:
          type: integer
          title: Points Without Peak
          description: Points whose curvature_peak is false (the curve passes them without a |curvature|
            maximum).
          default: 0
        svg_error:
          type: number
          title: Svg Error
          description: 'Largest distance (px) between the path''s SVG cubics and the fitted segments they
            stand for: 0 where the SVG is exact (lines, quadratics, cubics, rational arcs); trigonometric
            segments and rational ones with weights above 1 are written within 0.05 × tolerance.'
          default: 0.0
        max_interpolation_error:
          type: number
          title: Max Interpolation Error
        max_g1_angle:
          type: number
          title: Max G1 Angle
        max_curvature_mismatch:
          type: number
          title: Max Curvature Mismatch
        trace_samples:
          type: integer
          title: Trace Samples
        simplify_stopped:
          type: boolean
          title: Simplify Stopped
          description: '`simplify` reached its time budget on this path before it had tried every point.'
          default: false
        fit_stopped:
          type: boolean
          title: Fit Stopped
          description: 'The fit reached its time budget on this path before every span was within tolerance:
            no more points were inserted (`within_tolerance` and `max_error` say how close it is).'
          default: false
        notes:
          items:
            type: string
          type: array
          title: Notes
      type: object
      required:
      - status
      - converged
      - iterations
      - rounds
      - max_error
      - mean_error
      - tolerance
      - within_tolerance
      - max_interpolation_error
      - max_g1_angle
      - max_curvature_mismatch
      - trace_samples
      - notes
      title: VectorPathDiagnostics
      description: 'The fit of one path, measured on the returned segments against the trace.


        Distances to the trace and G1/G2 at joins are measured on the returned segments; the

        solver''s status, iterations and residuals are its own. The per-point curvature report of

        `/v1/curves` is not repeated here: send the points'' positions there for it.'
    VectorPoint:
      properties:
        index:
          type: integer
          title: Index
          description: Sample index on the trace.
        position:
          items:
            type: number
          type: array
          title: Position
          description: '[x, y] in image pixels (x right, y down, pixel edges).'
        kind:
          type: string
          enum:
          - corner
          - curvature-max
          - endpoint
          - junction
          title: Kind
        score:
          type: number
          title: Score
          description: Detector score in [0, 1] (0 for points inserted for fidelity).
        inserted:
          type: boolean
          title: Inserted
          description: Inserted by the fidelity loop, not by the detector.
        curvature_peak:
          anyOf:
          - type: boolean
          - type: 'null'
          title: Curvature Peak
          description: 'Whether the fitted curve''s |curvature| has a local maximum at this point (its
            parameter lies inside its segment). False for a boundary solution: the curve passes through
            the point at a segment end, where it is flattest or inflects (mostly points inserted for fidelity
            on flat or S-shaped stretches). Null for corners and the ends of open paths.'
      type: object
      required:
      - index
      - position
      - kind
      - score
      - inserted
      title: VectorPoint
      description: A salient point that became an input point of the fitted curve.
    VectorizeResponse:
      properties:
        image:
          additionalProperties: true
          type: object
          title: Image
          description: 'width, height, format, mode, ink (`dark` or `light`: as used), threshold (as used:
            ink is gray < threshold, or >= for light ink), binary.'
        paths:
          items:
            $ref: '#/components/schemas/VectorPath'
          type: array
          title: Paths
        junctions:
          items:
            additionalProperties: true
            type: object
          type: array
          title: Junctions
          description: Junction points centrelines pass through.
        failed:
          items:
            additionalProperties: true
            type: object
          type: array
          title: Failed
          description: Traces no curve could be fitted to (named, never dropped silently).
        segments:
          type: integer
          title: Segments
        simplify_stopped:
          type: boolean
          title: Simplify Stopped
          description: '`simplify` reached its time budget (`x-kcurve-limits.simplify_budget_seconds`)
            before it had tried every point: the paths (or pieces) it had not finished keep the points
            they were fitted with, still within tolerance; their diagnostics say so too.'
          default: false
        fit_stopped:
          type: boolean
          title: Fit Stopped
          description: 'The fit reached its time budget (`x-kcurve-limits.fit_budget_seconds`) before
            every path was within tolerance: the paths it had not finished are returned fitted through
            the points they had (some may stray beyond the tolerance: see each path''s `within_tolerance`);
            their diagnostics say so too.'
          default: false
        svg:
          type: string
          title: Svg
          description: 'SVG document: outlines filled even-odd, centrelines stroked with their width.'
        timings:
          additionalProperties:
            type: number
          type: object
          title: Timings
          description: 'Milliseconds per stage: decode, binarize, classify, trace, fit, export. In auto
            mode on more than one core a thick component is thinned beside the trace and fit: its wait,
            if any, counts in fit.'
      type: object
      required:
      - image
      - paths
      - junctions
      - failed
      - segments
      - svg
      - timings
      title: VectorizeResponse
      description: Paths, an SVG document in image coordinates, and per-stage timings (ms).
  x-kcurve-limits:
    max_points: 10000
    max_body_bytes: 8388608
    max_image_pixels: 16000000
    max_paths: 2000
    max_batch_items: 1000
    max_concurrency: usable CPUs / workers
    max_queue: 16
    request_timeout_seconds: 20.0
    simplify_budget_seconds: 10.0
    fit_budget_seconds: 15.0
    thinning_budget_pixel_passes: 1500000000.0
    body_timeout_seconds: 10.0
    max_abs_coordinate: 1000000000000.0
    max_iterations: 20000
    max_samples_per_segment: 256
  x-problem-types:
  - https://kcurve.dev/problems/body-timeout
  - https://kcurve.dev/problems/degenerate-input
  - https://kcurve.dev/problems/http-error
  - https://kcurve.dev/problems/internal
  - https://kcurve.dev/problems/invalid-image
  - https://kcurve.dev/problems/invalid-option
  - https://kcurve.dev/problems/invalid-points
  - https://kcurve.dev/problems/limit-exceeded
  - https://kcurve.dev/problems/malformed-json
  - https://kcurve.dev/problems/method-not-allowed
  - https://kcurve.dev/problems/non-finite-result
  - https://kcurve.dev/problems/not-found
  - https://kcurve.dev/problems/not-ready
  - https://kcurve.dev/problems/saturated
  - https://kcurve.dev/problems/timeout
  - https://kcurve.dev/problems/unsupported-media-type
  - https://kcurve.dev/problems/validation-error
  - https://kcurve.dev/problems/worker-lost
