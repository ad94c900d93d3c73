"""The named mutants of the mutation harness (:mod:`harness`): each one a small behaviour change
that a real bug could look like (off-by-one, flipped comparison, wrong sign, wrong constant,
dropped term), with the test files that should catch it.

Keep each ``old`` text short but unique in its module: ``tests/test_mutation_harness.py``
fails when one no longer occurs exactly once (a stale mutant after a refactor).  A mutant
whose survival has been shown to be harmless gets an ``equivalent`` reason (it then leaves
the non-equivalent score).
"""

from __future__ import annotations

from .harness import Mutant

STEP_KERNELS = "pursuit_env/step_kernels.py"
CONFIG = "pursuit_env/config.py"
RESET = "pursuit_env/reset.py"
GEOMETRY = "pursuit_env/geometry.py"
INFERENCE = "planners/inference.py"
RNG = "planners/paths/rng.py"
RRT_KERNEL = "planners/paths/rrt_kernel.py"
SIMPLIFY = "planners/paths/simplify.py"
WALK = "planners/paths/walk.py"
FAN = "planners/paths/fan.py"
MODELS = "planners/models.py"
CLEARANCE = "pursuit_env/clearance.py"
COMPILE_HELPER = "planners/compile_helper.py"
PRECOMPILE = "planners/precompile.py"
VECTOR = "pursuit_env/vector.py"
THREADS = "pursuit_env/threads.py"
STEP_WORKERS = "pursuit_env/step_workers.py"
PCG64 = "pursuit_env/pcg64.py"
BATCH = "planners/paths/batch.py"
ARGSORT = "planners/paths/argsort.py"
BOTTLENECKS = "planners/experiments/bottlenecks.py"

# the relevant tests per module, fast and pinpointed first (pytest stops at the first failure);
# tests/test_mutation_kills.py holds the tests written for the survivors of the first run
KILLS = "tests/test_mutation_kills.py"
ENV_TESTS = (
    "tests/test_env_rules.py",
    "tests/test_env_behaviour.py",
    "tests/test_rules_once.py",
    "tests/test_regression.py",
    KILLS,
)
GEOMETRY_TESTS = (
    "tests/test_geometry.py",
    "tests/test_rules_once.py",
    "tests/test_env_rules.py",
    "tests/test_regression.py",
    KILLS,
)
INFERENCE_TESTS = ("tests/test_inference.py", "tests/test_models.py", KILLS)
RRT_TESTS = ("tests/test_rrt.py", KILLS)
# the compiled RRT against a line-by-line transcription of OMPL's loop, bit for bit
RRT_LOOP_TESTS = (
    "tests/test_rrt_equivalence.py::test_compiled_rrt_is_the_ompl_loop_step_by_step",
    *RRT_TESTS,
)
MODEL_TESTS = ("tests/test_models.py", KILLS)
CLEARANCE_TESTS = ("tests/test_clearance.py", *GEOMETRY_TESTS)
PRECOMPILE_TESTS = ("tests/test_precompile.py",)
VECTOR_THREAD_TESTS = ("tests/test_vector_threads.py",)
STEP_WORKER_TESTS = ("tests/test_step_workers.py", "tests/test_vector_threads.py")
HARD_START_TESTS = (
    "tests/test_rrt.py::test_hard_starts_reach_the_escape_and_the_fallback_walk_unchanged",
)
FAN_TESTS = ("tests/test_fan.py", "tests/test_rrt.py")
PCG64_TESTS = ("tests/test_pcg64.py", "tests/test_vector_env.py")
BOTTLENECK_TESTS = (  # (its README test needs the README, which the copy does not hold)
    "tests/test_benchmark_targets.py::test_a_missed_target_names_the_stage_that_holds_it",
    "tests/test_benchmark_targets.py::test_scoring_beyond_the_target_and_runs_without_breakdowns",
)
VECTOR_STEP_TESTS = ("tests/test_vector_env.py", "tests/test_regression.py", *ENV_TESTS)

MUTANTS: tuple[Mutant, ...] = (
    # -- the walk's chord fan: planners/paths/fan.py ------------------------------------------
    Mutant(
        "pk-fan-no-end-tangent",
        FAN,
        "g1 = math.asin(min(delta / d1, 1.0)) + pad",
        "g1 = pad",
        "an arc is not widened by the tangents to the disc around its first end",
        FAN_TESTS,
    ),
    Mutant(
        "pk-fan-core-without-margin",
        FAN,
        "if rho < 2.0 * margin or rho >= far:",
        "if rho >= far:",
        "a core is made for a point within 2 margins of the edge's line",
        FAN_TESTS,
        equivalent=(
            "practically equivalent: such a point is farther than 2 delta from the edge itself "
            "(else it gets no fan). Beyond a corner, the edge spans an angle w with "
            "w d_c d_e ~ rho |ce| < 2 margin (d_c + d_e), below the corner margins g_c + g_e, "
            "so its core is empty. Beside the edge (only where the margin exceeds delta: long "
            "chords or edges), the core's chords end at least 2 margins past the line, so their "
            "midpoints lie inside and the exact test calls them blocked too, unless the point "
            "is within the tolerances of 2 margins from the line; the check is an early exit"
        ),
    ),
    Mutant(
        "pk-fan-core-to-the-chord-s-end",
        FAN,
        "far = _SHORT * speed * rho / (rho + 2.0 * margin) * _SHORT",
        "far = speed",
        "a core holds chords whose end only just reaches the edge's line",
        FAN_TESTS,
    ),
    Mutant(
        "pk-fan-core-margin-below-the-tolerances",
        FAN,
        "margin = max(delta, _TOL * (speed + abs(dx) + abs(dy) + abs(fx) + abs(fy)))",
        "margin = delta",
        "a core's margin ignores the segment test's tolerances, which grow with the lengths",
        FAN_TESTS,
    ),
    Mutant(
        "pk-fan-core-no-corner-margin",
        FAN,
        "g_c = math.asin(min(2.0 * margin / d_c, 1.0))",
        "g_c = 0.0",
        "a core reaches the direction of the edge's first corner",
        FAN_TESTS,
    ),
    Mutant(
        "pk-fan-inside-a-building",
        FAN,
        "        if inside:\n            return -1, 0",
        "        if inside and n < 0:\n            return -1, 0",
        "a point strictly inside a building gets a fan",
        FAN_TESTS,
    ),
    Mutant(
        "pk-fan-on-a-wall",
        FAN,
        "close2 = (2.0 * _CLIP * delta) ** 2",
        "close2 = 0.0",
        "a point within 2 delta of a wall gets a fan",
        FAN_TESTS,
    ),
    # -- the clearance grid: pursuit_env/clearance.py ------------------------------------------
    Mutant(
        "geo-grid-no-half-diagonal",
        CLEARANCE,
        "reach = 0.5 * math.sqrt(2.0) * (side + 2.0 * rel) + rel",
        "reach = rel",
        "a cell's bound is its centre's distance, not less the half-diagonal",
        CLEARANCE_TESTS,
    ),
    Mutant(
        "geo-grid-zero-is-blocked",
        CLEARANCE,
        "    if va < 0.0 or vb < 0.0:\n        return BLOCKED",
        "    if va <= 0.0 or vb < 0.0:\n        return BLOCKED",
        "a segment from a cell without a bound counts as blocked",
        CLEARANCE_TESTS,
    ),
    Mutant(
        "geo-grid-one-disc",
        CLEARANCE,
        "    s = va + vb\n",
        "    s = 2.0 * va\n",
        "the free test uses the start's disc twice",
        CLEARANCE_TESTS,
    ),
    Mutant(
        "geo-grid-inside-positive",
        CLEARANCE,
        "np.where(inside, -v, v)",
        "np.where(inside, v, v)",
        "a cell inside a building gets a positive (free) value",
        CLEARANCE_TESTS,
    ),
    Mutant(
        "geo-grid-bisect-zero-is-blocked",
        CLEARANCE,
        "            if v1 < 0.0:\n                return BLOCKED",
        "            if v1 <= 0.0:\n                return BLOCKED",
        "a point between the ends in a cell without a bound counts as blocked",
        CLEARANCE_TESTS,
    ),
    Mutant(
        "geo-grid-bisect-half-length",
        CLEARANCE,
        "if s > 0.0 and h * h * l2 < s * s:",
        "if s > 0.0 and 0.25 * h * h * l2 < s * s:",
        "a piece counts as half its length: its ends' discs cover it too early",
        CLEARANCE_TESTS,
    ),
    Mutant(
        "geo-grid-bisect-drops-pending",
        CLEARANCE,
        "            if n == 0:\n                return FREE",
        "            if n <= 1:\n                return FREE",
        "the last pending piece is never checked: free once the first half is covered",
        CLEARANCE_TESTS,
    ),
    # -- the env's rules: pursuit_env/step_kernels.py, config.py, reset.py -----------------
    Mutant(
        "core-wall-backoff-fraction",
        STEP_KERNELS,
        "f -= WALL_BACKOFF / length",
        "f -= WALL_BACKOFF",
        "blocked move backs off WALL_BACKOFF as a fraction of the move, not in distance",
        ENV_TESTS,
    ),
    Mutant(
        "core-wall-backoff-sign",
        STEP_KERNELS,
        "f -= WALL_BACKOFF / length",
        "f += WALL_BACKOFF / length",
        "blocked move stops WALL_BACKOFF past the wall entry instead of short of it",
        ENV_TESTS,
    ),
    Mutant(
        "core-goal-landing-radius",
        STEP_KERNELS,
        "and math.hypot(ex - gx, ey - gy) <= GOAL_RADIUS",
        "and math.hypot(ex - gx, ey - gy) <= 10.0 * GOAL_RADIUS",
        "a runner move lands on its goal from 10 goal radii away",
        ENV_TESTS,
    ),
    Mutant(
        "core-goal-stays",
        STEP_KERNELS,
        "if has_goal and math.hypot(ax - gx, ay - gy) <= GOAL_RADIUS:",
        "if has_goal and math.hypot(ax - gx, ay - gy) < 0.0:",
        "the runner can walk away from its goal once there",
        ENV_TESTS,
    ),
    Mutant(
        "core-detection-reward-signs",
        STEP_KERNELS,
        "rc, rr = (1.0, -1.0) if detected else (0.0, 0.0)",
        "rc, rr = (-1.0, 1.0) if detected else (0.0, 0.0)",
        "detection pays the chaser -1 and the runner +1",
        ENV_TESTS,
    ),
    Mutant(
        "core-goal-reward-to-chaser",
        STEP_KERNELS,
        "        rr += goal_reward",
        "        rc += goal_reward",
        "the goal reward is paid to the chaser instead of the runner",
        ENV_TESTS,
    ),
    Mutant(
        "core-truncation-off-by-one",
        STEP_KERNELS,
        "(not detected) and t >= max_cycles",
        "(not detected) and t > max_cycles",
        "truncation one step after max_cycles",
        ENV_TESTS,
    ),
    Mutant(
        "core-truncated-and-terminated",
        STEP_KERNELS,
        "return detected, (not detected) and t >= max_cycles",
        "return detected, t >= max_cycles",
        "a detection on the last step reports both terminated and truncated",
        ENV_TESTS,
    ),
    Mutant(
        "core-cone-full-angle",
        CONFIG,
        "math.cos(math.radians(fov) / 2.0)",
        "math.cos(math.radians(fov))",
        "the env's cone is fov_deg either side of the gaze (the full angle as the half-angle)",
        ENV_TESTS,
    ),
    Mutant(
        "core-speed-l1-norm",
        STEP_KERNELS,
        "norm = math.sqrt(vx * vx + vy * vy)",
        "norm = abs(vx) + abs(vy)",
        "velocity rescaling by the L1 norm instead of the Euclidean one",
        ENV_TESTS,
    ),
    Mutant(
        "core-bounds-no-upper-clip",
        STEP_KERNELS,
        "return min(max(ax + s * dx, x0), x1),",
        "return max(ax + s * dx, x0),",
        "the end of a move cut at the bounds is not clipped to x1 (rounding past the border)",
        ENV_TESTS,
    ),
    Mutant(
        "core-detection-switch-ignored",
        STEP_KERNELS,
        "return chaser_sees and detection",
        "return chaser_sees",
        "detection=False is ignored: sightings still detect",
        ENV_TESTS,
    ),
    Mutant(
        "core-oracle-coincident",
        STEP_KERNELS,
        "if 0.0 < dist <= oracle_range:",
        "if 0.0 <= dist <= oracle_range:",
        "oracle gaze looks 'toward' a runner at the chaser's own point (atan2(0, 0) = 0)",
        ENV_TESTS,
    ),
    Mutant(
        "core-landmark-exclusion",
        RESET,
        "return k + 1 if k >= exclude else k",
        "return k + 1 if k > exclude else k",
        "random landmarks may repeat the excluded one (runner starts on the chaser)",
        ENV_TESTS,
    ),
    # -- the batched env's blocks on threads: pursuit_env/vector.py, pursuit_env/threads.py --
    Mutant(
        "core-vector-actions-misaligned",
        VECTOR,
        "act[lo:hi], rows, params, ca)",
        "act[0 : hi - lo], rows, params, ca)",
        "every block of worlds steps with the first block's actions",
        VECTOR_THREAD_TESTS,
    ),
    Mutant(
        "core-step-workers-actions-misaligned",
        STEP_WORKERS,
        "act[lo:hi], rows, params, ca)",
        "act[0 : hi - lo], rows, params, ca)",
        "a chunk of a step steps with the first chunk's actions",
        STEP_WORKER_TESTS,
    ),
    Mutant(
        "core-step-batch-flags-swapped",
        STEP_KERNELS,
        "rew, term, trunc, sees_ = s",
        "rew, trunc, term, sees_ = s",
        "the batched step writes its terminated flags into truncated and back (the state's "
        "fields unpacked in the wrong order)",
        VECTOR_STEP_TESTS,
    ),
    Mutant(
        "core-opponents-parallel-world-index",
        VECTOR,
        "results[j] = self.agents[i].act(obs[i].copy(), got[i])",
        "results[j] = self.agents[i].act(obs[j].copy(), got[i])",
        "an opponent acting in parallel gets the observation of the j-th acting world, not its "
        "own (the two differ once a world is resetting)",
        ("tests/test_vector_threads.py",),
    ),
    Mutant(
        "core-step-workers-chunk-short",
        STEP_WORKERS,
        "hi = min(lo + chunk, n)",
        "hi = min(lo + chunk - 1, n)",
        "each chunk of a step leaves its last world unstepped",
        STEP_WORKER_TESTS,
    ),
    Mutant(
        "core-step-workers-spin-after-any-pause",
        STEP_WORKERS,
        "if not pause * 1e6 < self._spin_us:",
        "if self._spin_us <= 0.0:",
        "the workers spin after a pause longer than the spin too",
        STEP_WORKER_TESTS,
    ),
    Mutant(
        "core-pcg-no-rejection",
        PCG64,
        "        while leftover < threshold:",
        "        while leftover < _U(0):",
        "Lemire's bounded draws keep the biased values they should reject",
        PCG64_TESTS,
    ),
    Mutant(
        "core-pcg-stream-bit-lost",
        PCG64,
        "g[2] = (out[2] << _U(1)) | (out[3] >> _U(63))",
        "g[2] = out[2] << _U(1)",
        "a seeded generator's stream loses the top bit of its low word",
        PCG64_TESTS,
    ),
    Mutant(
        "core-threads-last-row-skipped",
        THREADS,
        "work(lo, min(lo + block, n))",
        "work(lo, min(lo + block, n - 1))",
        "the last row of a batch split over threads is never stepped",
        VECTOR_THREAD_TESTS,
    ),
    # -- pursuit_env/geometry.py: segment tests, cone, rays --------------------------------
    Mutant(
        "geo-crossing-non-strict",
        GEOMETRY,
        "if s1 * s2 < 0 and s3 * s4 < 0:",
        "if s1 * s2 <= 0 and s3 * s4 <= 0:",
        "touching a wall or corner counts as a proper crossing (blocked)",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-orientation-sign",
        GEOMETRY,
        "s2 = 0 if abs(d2) <= tol_ab else (1 if d2 > 0 else -1)",
        "s2 = 0 if abs(d2) <= tol_ab else (-1 if d2 > 0 else 1)",
        "the orientation sign of the edge's second end is flipped",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-strict-inside-boundary",
        GEOMETRY,
        "if abs(cr) <= EPS * scale * (scale + abs(px - x0) + abs(py - y0)):",
        "if abs(cr) < 0.0:",
        "point_strictly_inside counts boundary points by ray-casting parity (no on-edge rule)",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-midpoint-on-boundary",
        GEOMETRY,
        "return m_in and not m_on",
        "return m_in",
        "a segment whose midpoint lies on a wall is blocked when the parity says inside",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-touch-closed-segment",
        GEOMETRY,
        "if 0.0 < t < 1.0:",
        "if 0.0 <= t <= 1.0:",
        "vertices at the segment's end points are recorded as touches too",
        GEOMETRY_TESTS,
        equivalent=(
            "a touch at t = 0 or 1 only adds a zero-length piece, which the piece loop "
            "skips (nxt - prev > 1e-12); with only such touches the piece [0, 1] is tested "
            "at its midpoint by point_strictly_inside, the same arithmetic as the fused "
            "midpoint test (m_in and not m_on), so the boolean is the same"
        ),
    ),
    Mutant(
        "geo-cone-tolerance-sign",
        GEOMETRY,
        "if cosang < cos_half_fov - 1e-12:",
        "if cosang < cos_half_fov + 1e-12:",
        "the cone's edge is outside (tolerance of the wrong sign)",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-cone-no-sqrt",
        GEOMETRY,
        "cosang = (dx * math.cos(gaze) + dy * math.sin(gaze)) / math.sqrt(d2)",
        "cosang = (dx * math.cos(gaze) + dy * math.sin(gaze)) / d2",
        "the cone's cosine is divided by the squared distance",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-range-strict",
        GEOMETRY,
        "if d2 > range2:",
        "if d2 >= range2:",
        "a target at exactly the view range is out of range",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-ray-sign",
        GEOMETRY,
        "t = (qx * sy - qy * sx) / den  # distance along the ray",
        "t = (qx * sy + qy * sx) / den  # distance along the ray",
        "ray casting: wrong sign in the distance along the ray",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-bbox-xy-swap",
        GEOMETRY,
        "or bboxes[k, 1] >= hiy or bboxes[k, 3] <= loy:\n            continue\n        if _segment"
        "_blocked_by(ax, ay, bx, by, edges, starts[k], starts[k + 1], touches):\n"
        "            return True",
        "or bboxes[k, 1] >= hix or bboxes[k, 3] <= loy:\n            continue\n        if _segment"
        "_blocked_by(ax, ay, bx, by, edges, starts[k], starts[k + 1], touches):\n"
        "            return True",
        "any_blocked's box pre-filter compares the building's y0 with the segment's x range",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-sort-prefix-off-by-one",
        GEOMETRY,
        "while j >= 0 and a[j] > v:",
        "while j > 0 and a[j] > v:",
        "insertion sort never moves a value into slot 0 (touch parameters out of order)",
        GEOMETRY_TESTS,
    ),
    Mutant(
        "geo-bisect-returns-blocked",
        GEOMETRY,
        "            lo = mid\n    return lo",
        "            lo = mid\n    return hi",
        "free_fraction_bisect returns the blocked end of its bracket",
        GEOMETRY_TESTS,
    ),
    # -- planners/inference.py: log-space reductions, ESS, resampling ----------------------
    Mutant(
        "inf-lse-drops-max",
        INFERENCE,
        "return m + math.log(float(np.sum(_shifted_weights(a, m))))",
        "return math.log(float(np.sum(_shifted_weights(a, m))))",
        "log_sum_exp forgets to add back the subtracted maximum",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-lme-mean-of-logs",
        INFERENCE,
        "return log_sum_exp(a) - math.log(count)",
        "return float(np.mean(a))",
        "log_mean_exp is the mean of the log weights (Jensen-biased)",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-lme-axis-count",
        INFERENCE,
        "count = int(np.prod([a.shape[ax] for ax in axes]))",
        "count = int(a.shape[0])",
        "log_mean_exp along an axis divides by the length of axis 0",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-logz-sum",
        INFERENCE,
        "log_z = m + math.log(s1) - math.log(n)",
        "log_z = m + math.log(s1)",
        "importance sampling's log Z is the log of the sum of the weights, not their mean",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-ess-no-square",
        INFERENCE,
        "min(max(s1 * s1 / s2, 1.0), float(n))",
        "min(max(s1 / s2, 1.0), float(n))",
        "ESS is sum(w) / sum(w^2) instead of sum(w)^2 / sum(w^2)",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-normalize-by-max",
        INFERENCE,
        "return np.asarray(w / np.sum(w), dtype=np.float64)",
        "return np.asarray(w / np.max(w), dtype=np.float64)",
        "normalized_weights divides by the largest weight, not the sum",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-cdf-side-left",
        INFERENCE,
        'idx = np.searchsorted(cdf, u, side="right")',
        'idx = np.searchsorted(cdf, u, side="left")',
        "inverse CDF with side='left': a uniform on a CDF step can pick a zero-weight particle",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-systematic-off-by-one",
        INFERENCE,
        "return (rng.random() + np.arange(n)) / n",
        "return (rng.random() + np.arange(1, n + 1)) / n",
        "systematic resampling's points start at (u + 1) / n: the first stratum is skipped",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-stratified-one-uniform",
        INFERENCE,
        "return (rng.random(n) + np.arange(n)) / n",
        "return (rng.random() + np.arange(n)) / n",
        "stratified resampling draws one uniform for all strata (it becomes systematic)",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-collapse-check",
        INFERENCE,
        "if log_z == -math.inf:",
        "if log_z == math.inf:",
        "smc_step resamples even when every weight is zero",
        INFERENCE_TESTS,
    ),
    Mutant(
        "inf-accepts-plus-inf",
        INFERENCE,
        "    if m == math.inf:\n        first = int(np.flatnonzero(np.isposinf(out))[0])",
        "    if m != m:\n        first = int(np.flatnonzero(np.isposinf(out))[0])",
        "log weights of +inf are accepted",
        INFERENCE_TESTS,
    ),
    # -- planners/paths/: the compiled RRT, shortcuts, walk, xoshiro ------------------------
    Mutant(
        "pk-goal-bias-flipped",
        RRT_KERNEL,
        "to_goal = uniform01(rng_state) < goal_bias",
        "to_goal = uniform01(rng_state) > goal_bias",
        "the RRT samples the goal with probability 1 - goal_bias",
        RRT_TESTS,
    ),
    Mutant(
        "pk-goal-memo-any-blocked",
        RRT_KERNEL,
        "            if to_goal:\n                blocked_k = k\n",
        "            if True:\n                blocked_k = k\n",
        "a goal sample skips the motion check of a node whose extension in any direction was blocked",
        RRT_LOOP_TESTS,
    ),
    Mutant(
        "pk-goal-nearest-stale",
        RRT_KERNEL,
        "        if d2_goal < gbest:",
        "        if d2_goal < gbest and n < 64:",
        "the nearest node to the goal stops being updated once the tree has 64 nodes",
        RRT_LOOP_TESTS,
    ),
    Mutant(
        "pk-step-cap-doubled",
        RRT_KERNEL,
        "if d > step:",
        "if d > 2.0 * step:",
        "RRT extensions up to twice the range are not cut",
        RRT_TESTS,
    ),
    Mutant(
        "pk-interpolate-from-sample",
        RRT_KERNEL,
        "x = nx + (rx - nx) * t",
        "x = rx + (nx - rx) * t",
        "the new RRT node's x is interpolated from the sample instead of the nearest node",
        RRT_TESTS,
    ),
    Mutant(
        "pk-tolerance-squared",
        RRT_KERNEL,
        "if math.sqrt(d2_goal) <= tolerance:",
        "if d2_goal <= tolerance:",
        "goal test compares the squared distance with the tolerance",
        RRT_TESTS,
    ),
    Mutant(
        "pk-nearest-tie-last",
        RRT_KERNEL,
        "if d2 < best:",
        "if d2 <= best:",
        "the nearest-node scan keeps the last of equal distances, not the first",
        RRT_TESTS,
        equivalent=(
            "practically equivalent: the sequential scan (trees below 24 nodes) sees a tie only when "
            "two nodes are at exactly the same float distance from the sample; a duplicate "
            "node needs a sample equal to a node, probability ~0 for the uniform samples, and "
            "never the goal sample (a node at the goal ends the query at once); distinct "
            "nodes at bit-equal distances from a random sample have probability ~0 too"
        ),
    ),
    Mutant(
        "pk-xoshiro-rotation",
        RNG,
        "s[3] = _rotl(s[3], 45)",
        "s[3] = _rotl(s[3], 44)",
        "xoshiro256** state rotation by 44 instead of 45",
        RRT_TESTS,
    ),
    Mutant(
        "pk-xoshiro-scrambler",
        RNG,
        "result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)",
        "result = _rotl(s[1] * np.uint64(5), 8) * np.uint64(9)",
        "xoshiro256** output scrambler rotates by 8 instead of 7",
        RRT_TESTS,
    ),
    Mutant(
        "pk-uniform-bits",
        RNG,
        "return float(next_u64(s) >> np.uint64(11))",
        "return float(next_u64(s) >> np.uint64(10))",
        "uniform01 keeps 54 bits: values in [0, 2)",
        RRT_TESTS,
    ),
    Mutant(
        "pk-reduce-drops-endpoint",
        SIMPLIFY,
        "shift = p2 - p1 - 1",
        "shift = p2 - p1",
        "reduceVertices drops the far end vertex of an accepted shortcut too",
        RRT_TESTS,
    ),
    Mutant(
        "pk-shortcut-stale-lengths",
        SIMPLIFY,
        "        m = n\n        changed = True",
        "        m = n\n        changed = False",
        "partialShortcut keeps the arc lengths of the path before its last shortcut",
        RRT_TESTS,
    ),
    Mutant(
        "pk-walk-chord-unchecked",
        WALK,
        "if s_exit >= 0.0 and segment_free(",
        "if s_exit >= 0.0 or segment_free(",
        "the walk's plain chord is taken without the segment test",
        RRT_TESTS,
    ),
    Mutant(
        "pk-circle-entry-root",
        WALK,
        "s = -b + math.sqrt(disc)",
        "s = -b - math.sqrt(disc)",
        "the walk's circle exit takes the smaller root (where the path enters the circle)",
        RRT_TESTS,
    ),
    # -- planners/models.py: the nested models --------------------------------------------
    Mutant(
        "mod-runner-alpha-sign",
        MODELS,
        "return -self.config.alpha * self.visible_counts(chaser_paths, runner_paths, 0)",
        "return self.config.alpha * self.visible_counts(chaser_paths, runner_paths, 0)",
        "the runner's weight rewards being seen (exp(+alpha T_vis^R))",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-chaser-alpha-sign",
        MODELS,
        "r_logw + self.config.alpha * vis, axis=1",
        "r_logw - self.config.alpha * vis, axis=1",
        "the chaser's weight penalises seeing the runner (exp(-alpha T_vis^C))",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-chaser-first-step",
        MODELS,
        "runners.paths, sit.t + 1)",
        "runners.paths, sit.t)",
        "the chaser's T_vis^C also counts the current step t, not only the future",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-runner-first-step",
        MODELS,
        "self.visible_counts(chaser_paths, runner_paths, 0)",
        "self.visible_counts(chaser_paths, runner_paths, 1)",
        "the runner's T_vis^R skips step 0",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-chaser-lme-axis",
        MODELS,
        "r_logw + self.config.alpha * vis, axis=1)",
        "r_logw + self.config.alpha * vis, axis=0)",
        "the chaser's log-mean-exp runs over plans instead of runner samples",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-risk-mean-of-logs",
        MODELS,
        "log_mean_exp(per_chaser + chaser_log_weights, axis=1)",
        "np.mean(per_chaser + chaser_log_weights, axis=1)",
        "the runner's risk over M chasers is a mean of log weights (Jensen-biased)",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-goal-may-equal-start",
        MODELS,
        "(goal_idx >= start_idx), goal_idx + 1, goal_idx)",
        "(goal_idx > start_idx), goal_idx + 1, goal_idx)",
        "distinct_runner_goal: the goal can be the start landmark",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-goal-range",
        MODELS,
        "goal_idx = rng.integers(0, n_lm - 1, size=n)",
        "goal_idx = rng.integers(0, n_lm, size=n)",
        "distinct_runner_goal draws from n landmarks before skipping the start",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-motion-gaze-no-hold",
        MODELS,
        "np.where(moving[..., i], ang[..., i], out[..., i])",
        "np.where(moving[..., i], ang[..., i], initial)",
        "motion gaze resets to the initial heading when standing still",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-condition-undetected-inverted",
        MODELS,
        "r_logw[seen_before] = -np.inf",
        "r_logw[~seen_before] = -np.inf",
        "condition_undetected zeroes the runners that were NOT seen in the past",
        MODEL_TESTS,
    ),
    Mutant(
        "mod-visible-no-range",
        MODELS,
        "vis = visible(self.city, c, gaze, r, cfg.fov_deg, cfg.view_range)",
        "vis = visible(self.city, c, gaze, r, cfg.fov_deg)",
        "the models' visibility ignores their view range (unlimited)",
        MODEL_TESTS,
    ),
    Mutant(
        "pk-rrt-growth-drops-a-node",
        RRT_KERNEL,
        "copy_rows(grown, 0, nodes, 0, n)",
        "copy_rows(grown, 0, nodes, 0, n - 1)",
        "a tree that outgrows its arrays loses the position of its newest node",
        RRT_LOOP_TESTS,
    ),
    Mutant(
        "pk-grid-ring-column-short",
        RRT_KERNEL,
        "                    for y in range(y0, y1 + 1):",
        "                    for y in range(y0, y1):",
        "the nearest-node grid skips the last cell of each column of a ring",
        RRT_TESTS,
    ),
    Mutant(
        "pk-scan-min-skips-a-node",
        RRT_KERNEL,
        "    for i in range(1, n):\n        v = bits[i]",
        "    for i in range(2, n):\n        v = bits[i]",
        "the small tree's vectorized scan leaves the second node out of the minimum",
        RRT_LOOP_TESTS,
    ),
    Mutant(
        "pk-scan-tie-to-the-last",
        RRT_KERNEL,
        "        k = j if j < k else k",
        "        k = j if j != n else k",
        "the small tree's vectorized scan breaks ties to the largest index, not the smallest",
        RRT_LOOP_TESTS,
    ),
    Mutant(
        "pk-walk-skip-slack-halved",
        WALK,
        "    return dist <= (_NEAR_PATH + _ARC_SLACK * step) * speed",
        "    return dist <= (_NEAR_PATH + 0.5 * step) * speed",
        "the walk skips bisections whose end could still come near enough to the path",
        RRT_TESTS,
    ),
    Mutant(
        "pk-walk-first-bisection-reversed",
        WALK,
        "ang = _bisect_free(fan, a_blocked, a_free)",
        "ang = _bisect_free(fan, a_free, a_blocked)",
        "the walk's nearest free direction is refined from the wrong side",
        RRT_TESTS,
    ),
    Mutant(
        "pk-window-skips-nearer-segments",
        WALK,
        "if ex * ex + ey * ey > best * best * (1.0 + 1e-9):",
        "if ex * ex + ey * ey > best * best * 0.25:",
        "the walk's nearest path point passes over segments nearer than the best so far",
        RRT_TESTS,
    ),
    Mutant(
        "pk-escape-walk-loses-its-start",
        BATCH,
        "            copy_rows(out, 1, w, 0, w.shape[0])\n            return out, rejected, 0, True",
        "            copy_rows(out, 1, w, 0, w.shape[0])\n            return w, rejected, 0, True",
        "a walk from the escape move's end is returned without the start it escaped from",
        HARD_START_TESTS,
    ),
    Mutant(
        "pk-argsort-moves-equal-keys",
        ARGSORT,
        "while j > low and _lt(v, keys[order[j - 1]]):",
        "while j > low and not _lt(keys[order[j - 1]], v):",
        "the insertion sort moves a key past equal ones (ties ordered otherwise than numba's)",
        ("tests/test_argsort.py",),
    ),
    Mutant(
        "pk-helper-ignores-its-stamp",
        COMPILE_HELPER,
        'return not (_stamp(cache, "helper").exists() or _stamp(cache, "all").exists())',
        'return not _stamp(cache, "all").exists()',
        "a helper is started again on a kernel folder that a helper has already filled",
        PRECOMPILE_TESTS,
    ),
    Mutant(
        "pk-helper-takes-a-live-lock",
        COMPILE_HELPER,
        "            if holder > 0 and _alive(holder):\n                return False",
        "            if holder > 0 and not _alive(holder):\n                return False",
        "the helper's lock is taken from a live holder (two helpers compile at once)",
        PRECOMPILE_TESTS,
    ),
    Mutant(
        "pk-helper-read-only-paths",
        PRECOMPILE,
        "xy = np.array(city.landmark_xy[:2], dtype=np.float64)",
        "xy = np.asarray(city.landmark_xy[:2], dtype=np.float64)",
        "the helper compiles the walk's fallbacks for read-only paths, a specialization no "
        "plan uses",
        PRECOMPILE_TESTS,
    ),
)

MUTANTS += (
    Mutant(
        "pk-bottleneck-smallest-stage",
        BOTTLENECKS,
        "name = max(parts, key=lambda k: parts[k])",
        "name = min(parts, key=lambda k: parts[k])",
        "a missed target is said to be held by its smallest stage",
        BOTTLENECK_TESTS,
    ),
    Mutant(
        "pk-bottleneck-threads-ignored",
        BOTTLENECKS,
        'per_plan = parts["plans"] * threads / plans * 1e6',
        'per_plan = parts["plans"] / plans * 1e6',
        "a two-thread decision's cost per plan is not scaled to one thread's",
        BOTTLENECK_TESTS,
    ),
)


def by_name(names: list[str] | tuple[str, ...]) -> list[Mutant]:
    """The mutants called ``names`` (in that order); ``KeyError`` for an unknown name."""
    index = {m.name: m for m in MUTANTS}
    missing = [n for n in names if n not in index]
    if missing:
        raise KeyError(f"unknown mutants: {', '.join(missing)}")
    return [index[n] for n in names]
