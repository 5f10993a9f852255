"""The mutation score of ``make mutate``: reads mutmut's results (``mutants/**/*.meta``) and prints, per module,
killed / survived / untested mutants, the score and how many of the module's mutants were tried, then every
surviving mutant (``mutmut show NAME`` shows it).

Score = killed / (killed + survived + untested), with the mutants listed in :data:`EQUIVALENT` left out (a mutant
that no test can tell apart from the original: same behaviour by construction). A timeout counts as killed (the
mutant made the tests hang). Run as ``python -m tests.mutation_score [--earlier DIR ...] [MODULE_PREFIX ...]``.

mutmut forgets every result when the tests change, so a re-run of the survivors with new tests (``mutmut run
NAME ...``) leaves the others "not checked". ``--earlier DIR`` (a copy of ``mutants/`` taken before that re-run)
fills those in from the earlier run (repeat it, oldest first, for several): a mutant killed then is still killed,
as tests were only added.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

from mutmut.stats import status_by_exit_code

_DEAD_FIELDS = "the control message's type and conditions are never read: pump() dispatches on seq -1 alone"
_FALSY = "False -> None: read only as a truth value (a type error mypy --strict reports, not a behaviour)"
_PADDING = "pads with more zeros than 7 - len(values): only the first seven are ever read"
_CAST = "typing.cast(None, x) for cast(T, x): cast returns x unchanged at run time"
_TRUTH_ONLY = (
    "np.asarray without dtype=bool: the masks are only read as truth values, which bool or int give alike"
)
_NOT_GUIDANCE = (
    "markers() tests kind == 'guidance' only: any other kind string (or None) is a legs plan, as 'legs' is"
)
_NOT_LEGS = (
    "plan() tests kind == 'legs' only: any other kind string (or None) is a guidance plan, as 'guidance' is"
)
_GUIDANCE_MARKER = (
    "a guidance plan's marker is one GuidancePlanned: markers() reads neither the state nor the legs then"
)
_ROUNDING = "the exact marginals lie in [0, 1]: the clip only guards rounding, which no test input reaches"
_ALREADY_F64 = "the result is built from a float64 array: converting it to float64 again changes nothing"
_PROMOTED = (
    "np.asarray without dtype=float64: the arithmetic that follows promotes an int or float32 prior to float64 "
    "with the same values"
)
_GUARD = (
    "the errstate around the division: it never divides by zero (a zero denominator is replaced by 1), so "
    "nothing inside warns"
)
_UNUSED_FILL = "the value that replaces a zero denominator is never read: np.where picks the prior there"
_ENCODE_CACHE = "the encoding cache: an item encoded again is an equal message (speed, not behaviour)"
_SHORT_PATH = (
    "a path of one cell (or none) has nothing after the person's cell: path[1:] is empty, no risky line"
)
_FLOAT_ONES = (
    "np.ones without dtype=bool: the open mask is only summed and read as truth values, float ones alike"
)
_WALL_VALUE = "the prior given for walls is never used: from_prior replaces it by 0.5 (they start resolved)"
_PROMOTED_BY_PRIOR = (
    "np.array(cfg.prior) without dtype: a grid of floats, and Belief.from_prior makes it float64 itself"
)
_UNIFORM_LAYER = (
    "a uniform layer through prior_pmf: the same belief, bit for bit, as Belief.uniform (same_as; checked on the "
    "study grid, with and without an area)"
)
_INT_CELLS = (
    "np.asarray without dtype=float64: cell indices or metres are multiplied or shifted by floats next"
)
_PYPROJ_IN = "np.asarray without dtype=float64 before pyproj: pyproj converts its inputs to float64 itself"
_PYPROJ_OUT = (
    "np.asarray without dtype=float64 of pyproj's output: already float64 (or a Python float, which it makes)"
)
_CODEC_NAME = "encoding='UTF-8' for 'utf-8': one codec, names are case-insensitive"
_NO_REPLACE = (
    "Generator.choice(replace=None): read as a truth value, None draws without replacement as False does"
)
_ZEROS_F64 = "np.zeros without dtype=float64: float64 is np.zeros' default"
_WALL_WEIGHT = "the weight given to walls is never read: only the open cells share the targets"
_TIMING = "scheduling only (when pump yields to the other clients, or how long): speed, not behaviour"
# api.vehicle_control and api.vehicle_standing (session 6, docs/hardening.md)
_NOT_A_WAYPOINT = (
    "a seq below first_seq or past last_seq is no waypoint of the upload: index_of gives None and note_reached "
    "returns, so a range that starts at 0 or runs one further reaches the same items"
)
_STARTED_UPLOAD = (
    "a started leg has had begin_upload (generation >= 1), so generation > 0 and >= 0 agree whenever the leg is "
    "started"
)
_DEADLINE_UNREAD = "the deadline's value before the first turn: read only in the drones phase, which start_turn sets"
_EMPTY_LEG_CLOSED = (
    "_closed(None) for a leg with no cells: the new leg is not in the turn yet (start_turn sets _turn after), and "
    "a live plan never gives a drone an empty leg (plan, resume_live and next_leg skip it), so [] either way"
)
_TRUTH_FLAG = "False -> None: read only as a truth value (the pilot tests it with if/not)"
_WARM = (
    "a warm start changed, dropped or not kept for the next turn: the solvers reach the same optimum from any start "
    "(policy iteration exactly, value iteration to its tol), so only the number of iterations changes (speed); "
    "judged, not proven: policy iteration keeps the start policy's action on an exact tie"
)
_GUESS_WORK = "the work counters of a warm start (iterations, sweeps): never read"
_NEVER_EMPTY = "a plan's grid has at least two cells, so the information gain is never empty"
_NO_WALLS = "an all-open walls mask (a mission without an area) plans exactly as no walls"
_DEFAULT_INT = "numpy's default dtype for Python ints is int64 (and float64 for zeros): the same values"
_F64_CALLER = (
    "np.asarray without dtype=float64: every caller passes float64 already (Layouts.draw, choose, mars_value)"
)
_BOOL_CALLER = "np.asarray without dtype=bool: resolved and walls are bool arrays (the belief's mask, the mission's walls)"
_NEVER_NO_LAYOUT = (
    "at least one layout is always drawn (config.samples >= 1), so the paired difference is never empty"
)
_UNREAD = "an entry or column never read"
_TWO_OPT_NO_GAIN = (
    "a 2-opt candidate with j <= i walks the same order (j = i) or repeats cells (j < i), never shorter by the "
    "triangle inequality, so it is never taken"
)
_STRICT = "zip(strict=...) of lists that always have one entry per group: the length check never fires"
_CACHED = (
    "a cached bit or distance array looked up under another key, or not kept: it is computed again, the same array "
    "(speed, not behaviour)"
)
_TABLED = (
    "which way the bits or distances are computed, a whole-grid table or cell by cell: the same values "
    "(test_pricing_batched compares the two); the table's size cap is pinned on large grids, not its exact edge"
)
_ASTYPE_NONE = "astype(None) converts to float64, numpy's default dtype: the same values"
_RECURSION = (
    "which recursion fills the suffix table, the scalar or numpy's (or its n = 0 table): the same table bit for bit "
    "(test_sampling_exact compares them)"
)
_READ_ONLY = "the read-only flag of a cached table: nothing writes to it, so every read is the same"

# planner.evaluate, planner.humans, planner.oracle, planner.reach, planner.coverage, planner.baselines,
# planner.config (session 6, docs/hardening.md)
_NAN_NAME = "float('NAN'): float() reads the name case-insensitively, the same NaN"
_INT_MEAN = (
    "np.asarray without dtype=float64 of ints or floats: numpy's mean and std reduce ints in float64, the same values"
)
_NEGATIVE_SCORE = (
    "another negative score for a resolved or unreachable cell: any score below 0 means nothing left to walk to, "
    "and that branch does not read which cell it was"
)
_CONVERTED = (
    "np.asarray without its dtype: every reader converts it again (legal_actions, reachable, shortest_path) or "
    "multiplies it by float64, the same values"
)
_HELD_KARP_INF = "the table's start value and size: any value above every walk, and rows never read"
_HELD_KARP_SKIP = (
    "which table entries are extended: an entry left at the start value only adds more than it, and a walk back "
    "to a target already covered is never shorter (the distances obey the triangle inequality)"
)

# planner.mdp, planner.robot, planner.human (session 8, docs/hardening.md)
_MDP_WIDTH = (
    "the successors' integer width: int32 and int64 hold the same successors for every MDP that fits in memory (the "
    "cut at 2^31 - 1 states moves, or one width is used for all; 2^31 states need > 50 GB of MDP arrays)"
)
_EXACT_F32 = (
    "a float64 copy of float32 values: times the float32 gamma the product is exact in float64 (24-bit significands) "
    "and rounds, into the float32 Q row, to the float32 product"
)
_STABLE_START = "the first policy check sets the count to 0 (no policy before it) before anything reads it"
_UNCERTAINTY_F64 = "np.asarray without dtype=float64 before uncertainty(), which converts the PMF to float64 itself"
_NONE_F64 = "astype(None) or np.empty without dtype: float64, numpy's default, as asked"
_GAIN_CERTAIN = (
    "the PMF's clip to [0, 1] dropped or widened to 2: a p below 0 or above 1 gains 0 either way (H(p) is 0 there, "
    "and so is every entropy after a reading, whose posterior is then <= 0 or >= 1)"
)
_POLICY_NAME = "another default solver name: solve() runs policy iteration for every name but 'value'"
_LOOP_AGAIN = (
    "the loop over the sequences also when no other score is within 2e-12 of the best (or any count > 0): the loop "
    "can only end on a score within 1e-12 of the best, so it picks argmax's sequence (slower, the same leg)"
)
_H_EDGE = "1.0 for 0.0 where a reading cannot happen: the entropy H is 0 at both, so its term is 0 either way"

# mission.area, mission.geometry, mission.area_formats, mission.config (session 8, docs/hardening.md)
_ASCII_NAME = "'ASCII' for 'ascii': one codec, names are case-insensitive"
_MADE_BOOL = (
    "a mask without dtype=bool (float 0/1): SearchArea and everything_open pass every mask through _readonly, "
    "which makes it bool, the same cells"
)
_AREA_DEFAULT = "to_plane(..., 'area') without the field: 'area' is its default"
_EMPTY_SLICE = (
    "an empty range of columns or rows (c0 == c1 or r0 == r1) goes on: no boxes, an empty slice written, the "
    "same all-False mask as the early return"
)
_PREPARE = "shapely.prepare(None) does nothing: preparing only makes the predicates faster, their results the same"
_ALREADY_BOOL = "np.asarray without dtype=bool of shapely.contains_xy: it returns a bool array already"
_FLOAT_POSITIONS = (
    "np.array without dtype=float64: the positions are Python floats (polygons_of converts them), so it is "
    "float64 anyway"
)
_ONE_BRACE = (
    "ElementTree refuses a namespace holding '}' (its own separator), so a tag holds at most one '}': split, "
    "rsplit and any maxsplit give the same local name"
)
_ZERO_FIRST = "(0, 1)[0] and (1, 0)[1] are 0, as (0, 0)'s are"

# planner.reach, planner.baselines, planner.coverage, planner.config (session 8, docs/hardening.md)
_WHOLE_EDGES = "astype(None): float band edges, which int() turns into the same whole numbers (they were rounded)"
_OPEN_SWEEP = (
    "an all-open walls mask swept by sweep_around: the same path as the plain lawnmower (the same corners and tie "
    "order, and breadth-first walks that try N and S before E and W go rows first; every grid, start and band up "
    "to 6 x 6 checked)"
)
_ADJACENT = (
    "the neighbour shortcut of the sweep: a pair it no longer recognises is walked by shortest_path, which gives "
    "[cell] for a neighbour, and the changed test still holds only for neighbours (rows and columns are >= 0)"
)
_WHILE_UNEQUAL = "`>=` for `>` inside `while r != goal`: the two are never equal there"
_PARENT_SIGN = "the parents start at -2 for -1: only their sign is read (parent < 0: not reached yet)"
_FLOOR_DIV = "int(s / cols) for s // cols: s < rows * cols, far below 2**53, truncates to the same whole number"
_ABSENT = "posterior(p, None, ...): posterior reads present with np.asarray(dtype=bool), and None is False"
_LIMIT_AS_IS = "limit is n_cells either way (None when None), and path[:None] is the whole path"
_SURVEY_PMF = (
    "np.array(pmf) without dtype=float64: a PMF of 0/1 integers or booleans reads negative to itself; judged for "
    "float32 and float16 PMFs: no leg changed in 60 random surveys (the legs rank the cells' gains, which their "
    "rounding does not reorder); mars plan gives no PMF (an even 0.5 in float64)"
)
_SURVEY_DTYPE = (
    "the survey's robot MDP in float64 or float32 against the config's dtype: judged, not proven: no leg changed in "
    "300 random surveys (both solvers, tol 1e-6 to 0.3, leg_gamma up to 0.99)"
)
_ZERO_VALUES = (
    "the warm start's values are zeros, which value iteration converts to the MDP's dtype and starts from as it "
    "does without them; policy iteration reads only the policy"
)
_LEG_NEVER_EMPTY = (
    "a leg is never empty while a reachable cell is unflown: the drone's region has two cells or more, so it always "
    "has an open neighbour (best_leg; in a window, at least the cell it came from) or a cell to walk to"
)

#: mutant name -> why it is equivalent (docs/hardening.md lists them too)
EQUIVALENT: dict[str, str] = {
    "api.hub.x_control__mutmut_3": _DEAD_FIELDS,
    "api.hub.x_control__mutmut_4": _DEAD_FIELDS,
    "api.hub.x_control__mutmut_12": _DEAD_FIELDS,
    "api.hub.x_control__mutmut_13": _DEAD_FIELDS,
    "api.hub.x_pump__mutmut_4": "awaiting get() on a non-empty queue returns the same message get_nowait() would",
    "api.hub.x_pump__mutmut_21": _TIMING,
    "api.hub.x_pump__mutmut_23": _TIMING,
    "mavlink_io.command.xǁCommandTransactionǁ__init____mutmut_30": _FALSY,
    "mavlink_io.command.xǁCommandTransactionǁ__init____mutmut_32": _FALSY,
    "mavlink_io.command.x__p__mutmut_6": _PADDING,
    "mavlink_io.command.x__p__mutmut_7": _PADDING,
    "mavlink_io.command.x_reposition__mutmut_10": "drops frame=GLOBAL_RELATIVE_ALT, which is CommandSpec's default",
    "mission.metrics.x_compute_metrics__mutmut_10": "t0 = None on MissionCreated: the next line sets t0 = e.t_s",
    "planner.turns.x_drone_turn__mutmut_15": _NOT_GUIDANCE,
    "planner.turns.x_drone_turn__mutmut_23": _NOT_GUIDANCE,
    "planner.turns.x_drone_turn__mutmut_24": _NOT_GUIDANCE,
    "planner.turns.x_drone_turn__mutmut_44": _NOT_LEGS,
    "planner.turns.x_drone_turn__mutmut_54": _NOT_LEGS,
    "planner.turns.x_drone_turn__mutmut_55": _NOT_LEGS,
    "planner.turns.x_drone_turn__mutmut_58": _GUIDANCE_MARKER,
    "planner.turns.x_drone_turn__mutmut_59": _GUIDANCE_MARKER,
    "planner.count.x_condition_on_count__mutmut_29": "odds times max instead of over max: w e_(k-1) / e_k is the "
    "same for any scale of w (only the range of e_k changes)",
    "planner.count.x_condition_on_count__mutmut_36": "one more power sum: e_1..e_k never read it",
    "planner.count.x_condition_on_count__mutmut_41": "e_1..e_k start at 1.0 instead of 0.0: each is set before use",
    "planner.count.x_condition_on_count__mutmut_57": "(-1)**(i+1) == (-1)**(i-1) for every integer i",
    "planner.count.x_condition_on_count__mutmut_62": "the i = 0 term is e[m] * power[0]: e[m] is still 0 then",
    "planner.count.x_condition_on_count__mutmut_71": "ones_like(None) is a scalar 1 that broadcasts like ones_like(w)",
    "planner.count.x_condition_on_count__mutmut_84": _ROUNDING,
    "planner.count.x_condition_on_count__mutmut_85": _ROUNDING,
    "planner.count.x_condition_on_count__mutmut_92": _ROUNDING,
    "mission.belief.x_binary_entropy_bits__mutmut_52": _ALREADY_F64,
    "mission.belief.x_binary_entropy_bits__mutmut_54": _ALREADY_F64,
    "mission.belief.x_posterior__mutmut_3": _PROMOTED,
    "mission.belief.x_posterior__mutmut_5": _PROMOTED,
    "mission.belief.x_posterior__mutmut_8": _TRUTH_ONLY,
    "mission.belief.x_posterior__mutmut_10": _TRUTH_ONLY,
    "mission.belief.x_posterior__mutmut_37": _GUARD,
    "mission.belief.x_posterior__mutmut_38": _GUARD,
    "mission.belief.x_posterior__mutmut_39": _GUARD,
    "mission.belief.x_posterior__mutmut_40": _GUARD,
    "mission.belief.x_posterior__mutmut_61": _GUARD,
    "mission.belief.x_posterior__mutmut_63": _UNUSED_FILL,
    "mission.belief.x_posterior__mutmut_65": _ALREADY_F64,
    "mission.belief.x_posterior__mutmut_67": _ALREADY_F64,
    "mavlink_io.mission_protocol.x\u01c1Upload\u01c1_item__mutmut_9": _ENCODE_CACHE,
    "mavlink_io.mission_protocol.x\u01c1Upload\u01c1_item__mutmut_10": _ENCODE_CACHE,
    "mavlink_io.mission_protocol.x\u01c1Upload\u01c1__init____mutmut_25": "with_seq(i) of an item already numbered i "
    "is an equal item",
    "mavlink_io.mission_protocol.x\u01c1Upload\u01c1__init____mutmut_36": "last_seq = '' at construction: start() "
    "sets it to None before anything reads it",
    "mavlink_io.mission_protocol.x\u01c1Transfer\u01c1_expect__mutmut_4": "every caller expects one phase: joining one "
    "name puts no separator in",
    "mavlink_io.mission_protocol.x\u01c1Transfer\u01c1__init____mutmut_16": "_last = None at construction: only "
    "_resend reads it, after _arm has set it",
    "planner.guidance.x_cell_changes__mutmut_19": "argsort(kind='STABLE'): numpy reads the kind case-insensitively, "
    "the same stable sort",
    "planner.guidance.x_explain__mutmut_40": _SHORT_PATH,
    "planner.guidance.x_explain__mutmut_41": _SHORT_PATH,
    "mission.belief.x\u01c1Belief\u01c1uniform__mutmut_6": _FLOAT_ONES,
    "mission.belief.x\u01c1Belief\u01c1uniform__mutmut_8": _FLOAT_ONES,
    "mission.belief.x\u01c1Belief\u01c1uniform__mutmut_38": _WALL_VALUE,
    "mission.belief.x\u01c1Belief\u01c1uniform__mutmut_43": _WALL_VALUE,
    "mission.state.x_initial_state__mutmut_4": "walls = cfg.walls even without an area: all False then, as None is",
    "mission.state.x_initial_state__mutmut_15": _PROMOTED_BY_PRIOR,
    "mission.state.x_initial_state__mutmut_17": _PROMOTED_BY_PRIOR,
    "mission.state.x_initial_state__mutmut_21": _UNIFORM_LAYER,
    "mission.state.x_initial_state__mutmut_22": _UNIFORM_LAYER,
    "mission.grid.x\u01c1Grid\u01c1cell_center__mutmut_4": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1cell_center__mutmut_6": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1cell_center__mutmut_9": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1cell_center__mutmut_11": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1cell_corners__mutmut_5": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1cell_corners__mutmut_7": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1cell_corners__mutmut_15": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1cell_corners__mutmut_17": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1uv_to_latlon__mutmut_8": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1uv_to_latlon__mutmut_10": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1uv_to_latlon__mutmut_12": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1uv_to_latlon__mutmut_14": _INT_CELLS,
    "mission.grid.x\u01c1Grid\u01c1latlon_to_uv__mutmut_8": _PYPROJ_IN,
    "mission.grid.x\u01c1Grid\u01c1latlon_to_uv__mutmut_10": _PYPROJ_IN,
    "mission.grid.x\u01c1Grid\u01c1latlon_to_uv__mutmut_12": _PYPROJ_IN,
    "mission.grid.x\u01c1Grid\u01c1latlon_to_uv__mutmut_14": _PYPROJ_IN,
    "mission.grid.x\u01c1Grid\u01c1uv_to_latlon__mutmut_23": _PYPROJ_OUT,
    "mission.grid.x\u01c1Grid\u01c1uv_to_latlon__mutmut_25": _PYPROJ_OUT,
    "mission.grid.x\u01c1Grid\u01c1uv_to_latlon__mutmut_27": _PYPROJ_OUT,
    "mission.grid.x\u01c1Grid\u01c1uv_to_latlon__mutmut_29": _PYPROJ_OUT,
    "mission.grid.x\u01c1Grid\u01c1latlon_to_cell__mutmut_6": "the errstate around floor and the comparisons: NaN raises no warning in "
    "either (the NaN test passes under filterwarnings=error)",
    "mission.events.x_event_to_dict__mutmut_14": "list(v) for every element of a tuple field: the only one, "
    "LegAssigned.cells, holds only tuples",
    "mission.scenario.x\u01c1Scenario\u01c1load__mutmut_6": _CODEC_NAME,
    "mission.scenario.x\u01c1Scenario\u01c1save__mutmut_14": _CODEC_NAME,
    "mission.scenario.x\u01c1Scenario\u01c1random__mutmut_25": "cells[choice(n)] without an area: cells is arange(n) then, so it is choice(n) itself",
    "mission.scenario.x\u01c1Scenario\u01c1random__mutmut_28": _NO_REPLACE,
    "mission.scenario.x\u01c1Scenario\u01c1random__mutmut_36": _NO_REPLACE,
    "mission.scenario.x\u01c1Scenario\u01c1random__mutmut_43": "i / cols for i // cols: Scenario takes int() of each row, the floor of a non-negative",
    "mission.prior.x_layer_weights__mutmut_6": _ZEROS_F64,
    "mission.prior.x_layer_weights__mutmut_8": _ZEROS_F64,
    "mission.prior.x_layer_weights__mutmut_89": "a ring with no mass spread over its cells: 0 / n is the 0 they hold",
    "mission.prior.x_prior_pmf__mutmut_42": _WALL_WEIGHT,
    "mission.prior.x_prior_pmf__mutmut_52": _WALL_WEIGHT,
    "mission.prior.x_prior_pmf__mutmut_55": _ZEROS_F64,
    "mission.prior.x_prior_pmf__mutmut_57": _ZEROS_F64,
    "mission.prior.x_prior_pmf__mutmut_63": "one more pass of the water-filling: it ends at its break, each pass caps a cell",
    "mission.prior.x_prior_pmf__mutmut_70": "a cell at exactly MAX_P capped to MAX_P: the others' shares do not change",
    "mission.rules.x_person_action__mutmut_82": _CAST,
    "mission.rules.x_person_action__mutmut_146": _CAST,
    "mission.rules.x_legal_actions__mutmut_3": _TRUTH_ONLY,
    "mission.rules.x_legal_actions__mutmut_5": _TRUTH_ONLY,
    "mission.rules.x_legal_actions__mutmut_13": _TRUTH_ONLY,
    "mission.rules.x_legal_actions__mutmut_15": _TRUTH_ONLY,
    # mission.area, mission.geometry, mission.area_formats, mission.config (session 8)
    "mission.area.x__pack__mutmut_10": _ASCII_NAME,
    "mission.area.x__unpack__mutmut_9": _ASCII_NAME,
    "mission.area.x__unpack__mutmut_42": _MADE_BOOL,
    **{f"mission.area.x_everything_open__mutmut_{i}": _MADE_BOOL for i in (3, 5, 8, 10)},
    "mission.area.x\u01c1SearchArea\u01c1on__mutmut_9": _AREA_DEFAULT,
    "mission.area.x\u01c1SearchArea\u01c1plane__mutmut_6": _AREA_DEFAULT,
    **{f"mission.geometry.x_cell_centres_uv__mutmut_{i}": "np.indices without dtype=float64: int indices, and "
       "(c + 0.5) * s makes float64 of the same values" for i in (4, 6)},
    **{f"mission.geometry.x_cells_touching__mutmut_{i}": _EMPTY_SLICE for i in (37, 38)},
    "mission.geometry.x_cells_touching__mutmut_63": _PREPARE,
    "mission.geometry.x_centres_inside__mutmut_3": _PREPARE,
    **{f"mission.geometry.x_centres_inside__mutmut_{i}": _ALREADY_BOOL for i in (5, 7)},
    "mission.geometry.x_circle_ring__mutmut_5": "linspace(endpoint=None): read as a truth value, None leaves the "
    "end point out as False does",
    **{f"mission.geometry.x_minimum_rectangle_heading_deg__mutmut_{i}": _FLOAT_POSITIONS for i in (7, 9)},
    "mission.geometry.x_minimum_rectangle_heading_deg__mutmut_53": "[:5] of the rectangle's 5 coordinates: the "
    "fifth repeats the first, an edge of length 0, never the longest",
    "mission.geometry.x_minimum_rectangle_heading_deg__mutmut_60": "the first edge once more at the end: argmax "
    "takes the first of equal lengths, and the copy is the same vector",
    "mission.geometry.x_minimum_rectangle_heading_deg__mutmut_83": "(bearing + 90) % 180 for (bearing - 90) % 180: "
    "they differ by 180, one period (an ulp at most, which the rounding to 0.01 degree removes)",
    **{f"mission.geometry.x_to_plane__mutmut_{i}": "only an empty union has no area: every polygon left is valid, "
       "and a valid polygon's area is positive; an empty one has area 0, which the and and < forms refuse too"
       for i in (36, 37)},
    **{f"mission.area_formats.x__local__mutmut_{i}": _ONE_BRACE for i in (4, 5, 7)},
    "mission.area_formats.x_kml_polygons__mutmut_16": "outer = None before the boundaries: only `if not outer` "
    "reads it then, which None fails as [] does, and an outerBoundaryIs replaces it",
    "mission.area_formats.x_load_area__mutmut_15": _CODEC_NAME,
    "mission.config.x\u01c1MissionConfig\u01c1__post_init____mutmut_12": "'XX-_XX' for '-_': X is a letter, "
    "which isalnum() lets through already",
    **{f"mission.config.x\u01c1MissionConfig\u01c1from_dict__mutmut_{i}": _ZERO_FIRST for i in (150, 159)},
    **{f"api.vehicle_control.x\u01c1Leg\u01c1_reach_end__mutmut_{i}": _NOT_A_WAYPOINT for i in (3, 6)},
    "api.vehicle_control.x\u01c1Leg\u01c1note_progress__mutmut_11": _NOT_A_WAYPOINT,
    "api.vehicle_control.x\u01c1Leg\u01c1note_position__mutmut_5": _STARTED_UPLOAD,
    **{f"api.vehicle_control.x\u01c1TurnControl\u01c1__init____mutmut_{i}": _DEADLINE_UNREAD for i in (19, 20)},
    "api.vehicle_control.x\u01c1TurnControl\u01c1_start_leg__mutmut_15": _EMPTY_LEG_CLOSED,
    "api.vehicle_control.x\u01c1TurnControl\u01c1_turn_over__mutmut_2": _TRUTH_FLAG,
    "api.vehicle_standing.x\u01c1VehicleStanding\u01c1attempt__mutmut_1": _TRUTH_FLAG,
    "planner.step.x_plan_step__mutmut_30": _NO_WALLS,
    "planner.step.x__mdp_route__mutmut_79": "rollout_route never reads its mdp argument (it follows the policy)",
    "planner.step.x__mdp_route__mutmut_132": "float('-INF'): float() reads the name case-insensitively",
    "planner.step.x__mdp_route__mutmut_134": "kept = None for False: read only as a truth value (explain's `if kept`)",
    "planner.step.x__guidance__mutmut_30": "the memory's route is a Route or None (plan_arrays stores nothing else)",
    "planner.step.x__guidance__mutmut_32": "kept_line = '' for None: read only as `kept_line or the default line`",
    "planner.legs.x_mars_value__mutmut_60": _NEVER_EMPTY,
    "planner.legs.x_mars_value__mutmut_61": "astype(None) is astype(float64), numpy's default",
    "planner.legs.x_mars_value__mutmut_65": _NEVER_EMPTY,
    **{f"planner.windows.x_warm_guess__mutmut_{i}": _GUESS_WORK for i in (73, 74, 79, 80)},
    **{
        f"planner.windows.x_warm_guess__mutmut_{i}": _WARM
        for i in (20, 22, 23, 33, 35, 37, 38, 39, 44, 51, 53, 54, 55, 56, 57, 58, 62, 66, 71, 72)
    },
    **{f"planner.legs.x_drone_legs__mutmut_{i}": _WARM for i in (24, 36, 48)},
    "planner.legs.x_drone_legs__mutmut_1": "count_known's default True for False: its one caller, plan_arrays, "
    "always passes it",
    **{f"planner.legs.x_local_leg__mutmut_{i}": _WARM for i in (22, 23, 31, 35, 40)},
    **{f"planner.legs.x_mars_legs__mutmut_{i}": _WARM for i in (36, 37, 38, 39, 40, 41, 42, 56, 61)},
    **{f"planner.step.x__mdp_route__mutmut_{i}": _WARM for i in (34, 42, 48, 54, 56, 60, 63, 66)},
    "planner.step.x_plan_arrays__mutmut_19": "abs(goals_left - k) <= 1e-6 for < 1e-6: no float lies exactly 1e-6 "
    "from a whole number k >= 1 (the difference is exact there, and 1e-6 is no multiple of the float spacing), "
    "and holding the PMF to k = 0 changes nothing",
    "planner.sampling.x_sample_any_count__mutmut_3": _F64_CALLER,
    "planner.sampling.x_sample_any_count__mutmut_5": _F64_CALLER,
    "planner.tour.x_heuristic_order__mutmut_25": "the start is an int64 array already (TourTable converts it)",
    "planner.tour.x_heuristic_order__mutmut_27": "the start is an int64 array already (TourTable converts it)",
    "planner.tour.x_heuristic_order__mutmut_31": "cur = -2 for -1: only cur < 0 is read before the first pick",
    "planner.tour.x_heuristic_order__mutmut_57": _FALSY,
    "planner.tour.x_heuristic_order__mutmut_60": "range(k + 1) for range(k - 1): the extra i have empty j ranges",
    "planner.tour.x_heuristic_order__mutmut_64": _TWO_OPT_NO_GAIN,
    "planner.tour.x_heuristic_order__mutmut_66": _TWO_OPT_NO_GAIN,
    "planner.tour.x_heuristic_order__mutmut_83": _DEFAULT_INT,
    "planner.tour.x_heuristic_order__mutmut_85": _DEFAULT_INT,
    **{f"planner.layouts.x\u01c1Layouts\u01c1start__mutmut_{i}": _DEFAULT_INT for i in (9, 12, 15, 17)},
    "planner.layouts.x\u01c1Layouts\u01c1draw__mutmut_11": _F64_CALLER,
    "planner.layouts.x\u01c1Layouts\u01c1draw__mutmut_13": _F64_CALLER,
    "planner.hindsight.x_next_act__mutmut_10": "None for False in a bool array is False",
    "planner.hindsight.x_next_act__mutmut_11": "the act cell left open: the walker has acted there, so no layout has "
    "a target left on it and the route does not act there again",
    "planner.hindsight.x_choose__mutmut_21": "np.asarray without dtype=float64: the values reach Layouts.draw, which "
    "converts them to float64 the same",
    "planner.hindsight.x_choose__mutmut_23": "np.asarray without dtype=float64: the values reach Layouts.draw, which "
    "converts them to float64 the same",
    **{f"planner.hindsight.x_choose__mutmut_{i}": _BOOL_CALLER for i in (29, 31, 35, 37)},
    "planner.hindsight.x_choose__mutmut_58": "count >= 0 for > 0: with no target left every layout is empty, so "
    "the detonation cost (charged per target) prices nothing",
    # choose renumbered after the found-target lines (session 9, mut9h: was 126, 222, 224, 240)
    "planner.hindsight.x_choose__mutmut_151": "explore = None for False: read only as a truth value",
    **{f"planner.hindsight.x_choose__mutmut_{i}": _NEVER_NO_LAYOUT for i in (248, 250)},
    "planner.hindsight.x_choose__mutmut_266": "sample_hysteresis_unlikely >= margin for >: when they are equal the "
    "margin is set to the value it already has",
    "planner.hindsight.x_choose__mutmut_311": "the headline's p without an act cell: read only when there is one",
    **{f"planner.layouts.x\u01c1Layouts\u01c1shares__mutmut_{i}": _ZEROS_F64 for i in (3, 5)},
    "planner.hindsight.x_choose__mutmut_63": "missing_mass(..., None) for the resolved mask: the count puts no mass "
    "on a resolved or walled cell (live is 0 there), so counting those cells adds nothing",
    **{f"planner.sampling.x_suffix_esp__mutmut_{i}": _ZEROS_F64 for i in (6, 8, 47, 49, 77, 79)},
    "planner.sampling.x_suffix_esp__mutmut_16": "k == 0 and n == 0: with k = 0 or n = 0 the loops that follow set "
    "nothing, the table stays (1, 0, ...)",
    "planner.sampling.x_suffix_esp__mutmut_53": _UNREAD,
    "planner.sampling.x_suffix_esp__mutmut_56": "the power sums' column 0 is never read (t runs from 1)",
    "planner.sampling.x_suffix_esp__mutmut_84": "the t = 0 term is out[:, j] * power[:, 0]: both still 0 then",
    "planner.sampling.x_suffix_esp__mutmut_96": "(-1)**(t+1) == (-1)**(t-1) for every integer t",
    "planner.sampling.x_suffix_esp__mutmut_111": "axis=0 is ufunc.accumulate's default",
    "planner.sampling.x__split__mutmut_25": "the scale of no odds at all is never used",
    "planner.sampling.x__draw__mutmut_29": "side='left' is searchsorted's default",
    "planner.sampling.x__draw__mutmut_36": "the lower clip never acts: the threshold is below col[pos] and the "
    "column is non-increasing, so the first target is at pos or after",
    "planner.sampling.x__with_sure__mutmut_16": "np.sort's default axis is the last, axis 1 here",
    "planner.sampling.x_sample_exact__mutmut_3": _F64_CALLER,
    "planner.sampling.x_sample_exact__mutmut_5": _F64_CALLER,
    **{
        f"planner.tour.x\u01c1TourTable\u01c1__init____mutmut_{i}": _DEFAULT_INT
        for i in (3, 5, 48, 52, 55)
    },
    "planner.tour.x\u01c1TourTable\u01c1__init____mutmut_57": _UNREAD,
    **{
        f"planner.lookahead.x_best_two_leg__mutmut_{i}": "np.asarray(walls) without dtype=bool: the mask is read "
        "only through np.where and truth values, which 0/1 give alike"
        for i in (19, 21)
    },
    **{f"planner.lookahead.x_best_two_leg__mutmut_{i}": _F64_CALLER for i in (25, 27)},
    **{f"planner.lookahead.x_cone_max__mutmut_{i}": _F64_CALLER for i in (11, 13)},
    "planner.layouts.x__popcount__mutmut_1": "k == 12 through the general branch: the same counts",
    "planner.layouts.x\u01c1Layouts\u01c1__init____mutmut_15": _F64_CALLER,
    "planner.layouts.x\u01c1Layouts\u01c1__init____mutmut_17": _F64_CALLER,
    "planner.layouts.x\u01c1Layouts\u01c1__init____mutmut_25": "float zeros for the commits without a PMF: read "
    "with bool(), 0.0 is False",
    "planner.layouts.x\u01c1Layouts\u01c1__init____mutmut_27": "float zeros for the commits without a PMF: read "
    "with bool(), 0.0 is False",
    **{
        f"planner.hindsight.x__moves_from__mutmut_{i}": "zip(strict=...) of MOVES and MOVE_DELTAS: both have four"
        for i in (4, 7, 8)
    },
    # planner.evaluate, humans, oracle, reach, coverage, baselines, config (session 6)
    **{f"planner.evaluate.x__mean_ci__mutmut_{i}": _NAN_NAME for i in (13, 16)},
    "planner.evaluate.x\u01c1ResultRow\u01c1to_dict__mutmut_41": _NAN_NAME,
    **{f"planner.evaluate.x__mean_ci__mutmut_{i}": _INT_MEAN for i in (3, 5)},
    "planner.evaluate.x_episode_noise_seed__mutmut_8": "generate_state(2)[0] is generate_state(1)[0]: the words "
    "come from one stream, the first the same",
    "planner.evaluate.x_run_episode__mutmut_105": "the legs plan without the person's action as new events: they "
    "feed only that plan's changes and alerts (its explanation), which the person never sees (it acts on the "
    "guidance plan's), and none of them goes into the legs or the memory",
    # planner.evaluate (session 8)
    "planner.evaluate.x_run_episode__mutmut_21": "the mission's walls handed on without an area too: then they are "
    "all False, and every reader takes an all-open grid as no walls (legal_actions, reachable; shortest_path takes "
    "the first move in N, S, E, W order that stays shortest, on an open grid a north or south one while the rows "
    "differ: the rows-first Manhattan walk, also checked on every start and goal of 11 grids up to 12x12 and "
    "2x30; so the greedy person's steps and the oracle's distances are the same)",
    "planner.evaluate.x_run_episode__mutmut_57": "actions[0] even when the guidance shows no action (an IndexError): "
    "a round's guidance always shows one (the MDP rollout takes at least one action; the hindsight route is "
    "empty only when no layout has a target left, and in a round the count is known, so every layout holds the "
    "targets still missing); judged, not proven: no round tried showed none (414 rounds on 2x2 to 9x5 grids, every variant and "
    "person, walled-off starts)",
    **{f"planner.humans.x_greedy_action__mutmut_{i}": _NEGATIVE_SCORE for i in (19, 35)},
    **{f"planner.humans.x\u01c1SimulatedPerson\u01c1choose__mutmut_{i}": _CONVERTED for i in (29, 31, 33, 35, 40, 42)},
    **{f"planner.oracle.x_oracle_moves__mutmut_{i}": _HELD_KARP_INF for i in (20, 21, 26, 37)},
    **{f"planner.oracle.x_oracle_moves__mutmut_{i}": _HELD_KARP_SKIP for i in (45, 46, 48, 54)},
    "planner.oracle.x_oracle_moves__mutmut_75": "best[(1 >> k) - 1] is best[-1], the last row: the full mask",
    # planner.mdp (session 8)
    "planner.mdp.x__horizon_steps__mutmut_3": "gamma 0: one doubling step instead of none adds 0 times the "
    "successors' rewards",
    **{f"planner.mdp.x__shifted_values__mutmut_{i}": _EXACT_F32 for i in (9, 11)},
    **{
        f"planner.mdp.x_evaluate_policy__mutmut_{i}": "np.asarray(terminal) without dtype=bool: a tuple of bools "
        "is a bool array"
        for i in (8, 10)
    },
    **{f"planner.mdp.x_evaluate_policy__mutmut_{i}": _MDP_WIDTH for i in range(18, 26)},
    "planner.mdp.x_evaluate_policy__mutmut_50": "the largest |reward| also without states: acc holds the sink's "
    "reward, 0, so the scale is 0.0 as given",
    "planner.mdp.x_evaluate_policy__mutmut_54": "the horizon of an MDP without states: there is nothing to sum, the "
    "values are empty whatever the steps",
    "planner.mdp.x_evaluate_policy__mutmut_64": "g <= 1e-300 for <: at g = 1e-300 exactly the terms left weigh "
    "1e-300 of a reward, far below any tol",
    **{f"planner.mdp.x_move_table__mutmut_{i}": _DEFAULT_INT for i in (8, 10)},
    **{
        f"planner.mdp.x_q_values__mutmut_{i}": "the gathers instead of the array shifts: grid_shape is given only "
        "when actions 0-3 are move_table's moves, whose successors the shifts read (speed, not behaviour)"
        for i in (9, 10)
    },
    **{f"planner.mdp.x_value_iteration__mutmut_{i}": _STABLE_START for i in (21, 22)},
    # planner.robot (session 8)
    **{f"planner.robot.x_manhattan_sum__mutmut_{i}": _DEFAULT_INT for i in (4, 6, 9, 11, 14, 16)},
    **{f"planner.robot.x_paper_cell_reward__mutmut_{i}": _UNCERTAINTY_F64 for i in (11, 13)},
    "planner.robot.x_paper_cell_reward__mutmut_15": "beta != 0 or others: the distance term is beta times the summed "
    "distances, 0 when beta is 0 and an array of zeros without others, so adding it changes nothing",
    **{f"planner.robot.x_solve__mutmut_{i}": _POLICY_NAME for i in (1, 2)},
    **{f"planner.robot.x_paper_legs__mutmut_{i}": _POLICY_NAME for i in (3, 4)},
    "planner.robot.x_paper_legs__mutmut_8": "the shape's rows are never read: only follow() uses the shape, and only "
    "its columns",
    **{f"planner.robot.x_joint_mdp__mutmut_{i}": _UNCERTAINTY_F64 for i in (17, 19)},
    "planner.robot.x_joint_mdp__mutmut_46": "reshape(m, -2): numpy infers any negative size as it does -1",
    **{f"planner.robot.x_joint_mdp__mutmut_{i}": _NONE_F64 for i in (69, 71)},
    **{
        f"planner.robot.x_joint_mdp__mutmut_{i}": "float64 joint indices: exact below 2^53, and nxt is int64, "
        "which the assignment converts them to"
        for i in (86, 88)
    },
    **{f"planner.robot.x_information_gain__mutmut_{i}": _GAIN_CERTAIN for i in (3, 4, 13)},
    **{f"planner.robot.x_information_gain__mutmut_{i}": _H_EDGE for i in (43, 57)},
    **{f"planner.robot.x_best_leg__mutmut_{i}": _NONE_F64 for i in (74, 76)},
    "planner.robot.x_best_leg__mutmut_106": "argmax(None) is 0: then every score at or above the first one counts "
    "as a near-tie (the best among them), more than one unless the first is the best, and the loop over the "
    "sequences picks what argmax would have (slower, the same leg)",
    "planner.robot.x_best_leg__mutmut_111": "score > top - 2e-12 for >=: a sequence exactly 2e-12 below the best "
    "cannot win the loop (only one within 1e-12 of the best can), so counting it or not picks the same leg",
    **{f"planner.robot.x_best_leg__mutmut_{i}": _LOOP_AGAIN for i in (113, 114)},
    "planner.robot.x_best_leg__mutmut_122": "the loop over the sequences from 0: the first is not better than itself "
    "by 1e-12, the same pick",
    "planner.robot.x_best_leg__mutmut_148": "leg[-1] even when the leg is empty: the greedy cells only follow a "
    "non-empty exhaustive part (an empty one returns () before, and steps 0 fails in _sequences)",
    # planner.human (session 8)
    **{f"planner.human.x_human_mdp__mutmut_{i}": _DEFAULT_INT for i in (26, 28)},
    **{
        f"planner.human.x_human_mdp__mutmut_{i}": "the safe-leave rule also at safe_leave_p >= 1: it bars leaving "
        "cells with p above it, and no probability is above 1"
        for i in (39, 40)
    },
    "planner.human.x_solve_human__mutmut_25": "human_stages < 1 for <= 1: with one stage the staged loop, range(1, 1), "
    "runs no stage and the first stage's solution comes back",
    **{f"planner.human.x_solve_human__mutmut_{i}": _NONE_F64 for i in (34, 48, 50)},
    "planner.human.x_solve_human__mutmut_61": "astype(None) before the assignment into the act row, which converts "
    "to the reward's dtype anyway",
    "planner.human.x_route_value__mutmut_14": "float('-INF'): float() reads the name case-insensitively",
    # planner.reach, planner.baselines, planner.coverage (session 8)
    "planner.baselines.x_band__mutmut_2": _WHOLE_EDGES,
    "planner.baselines.x_lawnmower_path__mutmut_1": _OPEN_SWEEP,
    **{f"planner.reach.x_sweep_around__mutmut_{i}": _CONVERTED for i in (3, 5)},
    **{f"planner.reach.x_sweep_around__mutmut_{i}": _ADJACENT for i in (81, 85)},
    **{f"planner.reach.x__manhattan__mutmut_{i}": _WHILE_UNEQUAL for i in (11, 23)},
    **{f"planner.reach.x_shortest_path__mutmut_{i}": _TRUTH_ONLY for i in (8, 10)},
    **{f"planner.reach.x_shortest_path__mutmut_{i}": _DEFAULT_INT for i in (17, 20)},
    "planner.reach.x_shortest_path__mutmut_23": _PARENT_SIGN,
    "planner.reach.x_shortest_path__mutmut_71": _FLOOR_DIV,
    "planner.coverage.x__read__mutmut_5": _ABSENT,
    **{f"planner.coverage.x_coverage_path__mutmut_{i}": _ABSENT for i in (111, 204)},
    **{f"planner.coverage.x_coverage_path__mutmut_{i}": _LIMIT_AS_IS for i in (34, 46)},
    **{f"planner.coverage.x_coverage_path__mutmut_{i}": _SURVEY_PMF for i in (89, 91)},
    **{f"planner.coverage.x_coverage_path__mutmut_{i}": _SURVEY_DTYPE for i in (175, 179)},
    **{f"planner.coverage.x__window_legs__mutmut_{i}": _SURVEY_DTYPE for i in (81, 85)},
    "planner.coverage.x_coverage_path__mutmut_140": _WARM,
    **{f"planner.coverage.x__window_legs__mutmut_{i}": _WARM for i in (106, 117, 119, 120, 121, 131, 133, 149, 153)},
    **{f"planner.coverage.x__window_legs__mutmut_{i}": _GUESS_WORK for i in (134, 135, 144, 145)},
    **{f"planner.coverage.x__window_legs__mutmut_{i}": _ZERO_VALUES for i in (132, 141, 143)},
    **{f"planner.coverage.x_coverage_path__mutmut_{i}": _LEG_NEVER_EMPTY for i in (150, 196)},
    "planner.coverage.x__window_legs__mutmut_190": _LEG_NEVER_EMPTY,
    # session 8 (lead): the functions added after their modules were mutated (reachable targets, the exploring
    # mode, the false-negative knobs)
    **{
        f"mission.scenario.x_reachable_from__mutmut_{i}": "the mask without dtype=bool: ndimage.label takes every "
        "nonzero cell as open in any dtype, and walk[start] = True makes the start nonzero in any dtype"
        for i in (3, 5)
    },
    "mission.scenario.x\u01c1Scenario\u01c1random__mutmut_37": "(area is not None) or True: without an area cells is "
    "np.arange(n_cells), so cells[gen.choice(cells.size, ...)] is the same draw as gen.choice(n_cells, ...)",
    **{
        f"mission.scenario.x\u01c1Scenario\u01c1random__mutmut_{i}": "replace=None for False: numpy's choice reads it "
        "as a truth value"
        for i in (40, 48)
    },
    "mission.scenario.x\u01c1Scenario\u01c1random__mutmut_55": "int(i) / cols for //: _cell() int()s the row, and "
    "truncating a non-negative quotient is flooring it",
    **{
        f"planner.explore.x_explore_goal__mutmut_{i}": "live without dtype=float64: its one caller, choose(), hands "
        "it float64 probabilities"
        for i in (14, 16)
    },
    **{
        f"planner.explore.x_explore_goal__mutmut_{i}": "walls without dtype=bool: reachable() converts them itself"
        for i in (33, 35)
    },
    **{
        f"planner.explore.x_explore_goal__mutmut_{i}": "a person coordinate added or swapped in the heading's tie "
        "break shifts every tied cell's 'along' by the same constant, so the furthest one is the same"
        for i in (56, 57, 59)
    },
    **{
        f"planner.explore.x_walk_route__mutmut_{i}": "zip(strict=...) of MOVE_DELTAS and MOVES: both have four"
        for i in (12, 15, 16)
    },
    # session 9 (mut9h): the functions the speed-up rewrote or added (Layouts.step/costs_of/_bit/_left/_extra_on,
    # _bit_table, TourTable.to/walks/_grid_table/_axis_distance, ...)
    **{f"planner.layouts.x\u01c1Layouts\u01c1_bit__mutmut_{i}": _CACHED for i in (9, 10, 12, 13, 14, 24, 46)},
    **{f"planner.layouts.x\u01c1Layouts\u01c1_bit__mutmut_{i}": _TABLED for i in (22, 23)},
    **{f"planner.layouts.x\u01c1Layouts\u01c1_bit__mutmut_{i}": _DEFAULT_INT for i in (41, 43)},
    **{f"planner.layouts.x__bit_table__mutmut_{i}": _READ_ONLY for i in (18, 19)},
    **{f"planner.layouts.x\u01c1Layouts\u01c1_left__mutmut_{i}": _STRICT for i in (5, 9, 10)},
    **{f"planner.layouts.x\u01c1Layouts\u01c1_extra_on__mutmut_{i}": _STRICT for i in (22, 25, 26)},
    **{f"planner.layouts.x\u01c1Layouts\u01c1costs_of__mutmut_{i}": _STRICT for i in (20, 23, 24, 34, 37, 38)},
    "planner.layouts.x\u01c1Layouts\u01c1_extra_on__mutmut_3": "enter_cost >= 0 for > 0: at 0 the extra charge is 0 times the layouts, "
    "which adds 0.0 to every cost",
    "planner.layouts.x\u01c1Layouts\u01c1_passing__mutmut_2": "a share of 0 made risky: the charge is times the layouts with a target there, none",
    "planner.layouts.x\u01c1Layouts\u01c1costs_of__mutmut_46": "each walker's base computed again under its own detonations (the check looks up "
    "id(None)): the same values, stored under the same key",
    "planner.layouts.x\u01c1Layouts\u01c1costs_of__mutmut_54": "the walkers' bases stacked even when they are one array: broadcasting adds the same "
    "base to every walker's walks",
    "planner.layouts.x\u01c1Layouts\u01c1costs_of__mutmut_77": "np.concatenate of one group's costs: a copy of the same array",
    "planner.layouts.x\u01c1Layouts\u01c1moved__mutmut_3": _FALSY,
    "planner.layouts.x\u01c1Layouts\u01c1draw__mutmut_110": "reshape(None) keeps the shape: the PMF is (rows, cols)",
    **{f"planner.layouts.x\u01c1Layouts\u01c1draw__mutmut_{i}": _TABLED for i in (94, 97)},
    **{f"planner.tour.x\u01c1TourTable\u01c1_axis_distance__mutmut_{i}": _CACHED for i in (2, 3, 9)},
    **{f"planner.tour.x\u01c1TourTable\u01c1to__mutmut_{i}": _CACHED for i in (6, 7, 25)},
    **{f"planner.tour.x\u01c1TourTable\u01c1to__mutmut_{i}": _READ_ONLY for i in (23, 24)},
    **{f"planner.tour.x\u01c1TourTable\u01c1_grid_table__mutmut_{i}": _READ_ONLY for i in (20, 21)},
    "planner.tour.x\u01c1TourTable\u01c1_axis_distance__mutmut_6": _ASTYPE_NONE,
    "planner.tour.x\u01c1TourTable\u01c1walk__mutmut_52": _ASTYPE_NONE,
    **{f"planner.tour.x\u01c1TourTable\u01c1__init____mutmut_{i}": _DEFAULT_INT for i in (82, 84)},
    "planner.tour.x\u01c1TourTable\u01c1__init____mutmut_120": _TABLED,
    **{f"planner.sampling.x__suffix_esp_scalar__mutmut_{i}": _DEFAULT_INT for i in (24, 26)},
    **{f"planner.sampling.x__suffix_table__mutmut_{i}": _RECURSION for i in (2, 3, 5, 8)},
    "planner.sampling.x__suffix_table__mutmut_1": _RECURSION + "; beyond RECURSION_CELLS (with or) only k = 1 "
    "fits SCALAR_RECURSION, where Newton's identities give the suffix sums, added in the same order as the scalar "
    "recursion adds them: the same table",
    "planner.lookahead.x_best_two_leg__mutmut_233": "return for break where the greedy part finds no open "
    "neighbour: it runs only for legs of more than 3 cells, so the last cell always has the one before it on the "
    "leg (entered, so open) as a neighbour, and that branch is never reached",
    "planner.lookahead.x_best_two_leg__mutmut_124": "max(axis=+1) of the (D, S) single legs: axis 1 is the last",
    "planner.lookahead.x_best_two_leg__mutmut_134": "1.0 for the bound where no single leg from a pair's end is "
    "valid: a valid pair's end has the leg back along the pair, so that happens only under pairs that are -inf "
    "already",
    **{f"planner.lookahead.x_lookahead_legs__mutmut_{i}": "the values' copy without dtype=float64: best_two_leg "
       "converts them to float64 itself, and 0.0 written into a read cell is exact in any dtype" for i in (4, 6)},
    "planner.hindsight.x_plan_route__mutmut_28": "path[:-2] for path[:-1]: the current cell is path[-1] and never "
    "earlier on the path (moves only enter cells not on it)",
    **{
        f"planner.hindsight.x_plan_route__mutmut_{i}": "the share on the current cell without the walker's masks: a "
        "route enters each cell once, so no target there is resolved yet, and where a route starts from a walker "
        "that acted (next_act) its cell is closed in open_cells, so no act is offered either way"
        for i in (30, 32)
    },
    "planner.hindsight.x_plan_route__mutmut_70": "sc < lowest + 1e-9 for <=: the lowest always passes (costs are far "
    "below 1e7, where adding 1e-9 would be lost)",
    "planner.hindsight.x_plan_route__mutmut_74": "the route's mean cost left to the end, from its last walker: "
    "costs_of prices a step's walkers exactly as each alone (test_pricing_batched), so the same float",
    **{f"planner.tour.x\u01c1TourTable\u01c1_grid_table__mutmut_{i}": _ASTYPE_NONE for i in (5, 12)},
    "planner.tour.x\u01c1TourTable\u01c1to__mutmut_1": _TABLED,
    **{f"planner.tour.x\u01c1TourTable\u01c1walks__mutmut_{i}": _TABLED for i in (10, 13)},
    "planner.tour.x\u01c1TourTable\u01c1walk__mutmut_25": "a (2,) start through the per-layout branch: the same distances broadcast to every layout "
    "(test_pricing_batched compares the two)",
    **{f"planner.tour.x\u01c1TourTable\u01c1walk__mutmut_{i}": _DEFAULT_INT for i in (10, 12, 16, 18, 21, 23)},
    **{f"planner.tour.x\u01c1TourTable\u01c1walks__mutmut_{i}": _DEFAULT_INT for i in (7, 9, 22, 24, 31, 33)},
}

KILLED = {"killed", "timeout", "caught by type check", "segfault"}


def results(root: Path = Path("mutants")) -> dict[str, str]:
    """Every mutant tried so far -> its status ("killed", "survived", "no tests", "not checked", ...)."""
    out: dict[str, str] = {}
    for meta in sorted(root.rglob("*.py.meta")):
        data = json.loads(meta.read_text(encoding="utf-8"))
        for name, code in data.get("exit_code_by_key", {}).items():
            out[name] = status_by_exit_code[code]
    return out


def module_of(mutant: str) -> str:
    """``planner.step.x_plan_step__mutmut_3`` -> ``planner.step``."""
    head = mutant.split("__mutmut_")[0]
    parts = head.split(".")
    return ".".join(p for p in parts if not p.startswith(("x_", "x\u01c1")))


def main(argv: list[str]) -> int:
    merged: dict[str, str] = {}
    while argv[:1] == ["--earlier"]:  # oldest first: a later run's result replaces an earlier one's
        merged.update(
            {k: v for k, v in results(Path(argv[1])).items() if v != "not checked" or k not in merged}
        )
        argv = argv[2:]
    merged.update({k: v for k, v in results().items() if v != "not checked" or k not in merged})
    prefixes = tuple(argv) or ("",)
    statuses = {k: v for k, v in merged.items() if k.startswith(prefixes) and v != "not checked"}
    if not statuses:
        print("no mutation results yet: run `make mutate` first", file=sys.stderr)
        return 1
    per_module: dict[str, Counter[str]] = {}
    survivors: list[str] = []
    wrongly_equivalent: list[str] = []
    for name, status in sorted(statuses.items()):
        counts = per_module.setdefault(module_of(name), Counter())
        if name in EQUIVALENT and status in KILLED:
            wrongly_equivalent.append(name)  # a test tells it apart: not equivalent after all
        if name in EQUIVALENT and status not in KILLED:
            counts["equivalent"] += 1
        elif status in KILLED:
            counts["killed"] += 1
        elif status == "survived":
            counts["survived"] += 1
            survivors.append(name)
        elif status == "no tests":
            counts["untested"] += 1
            survivors.append(name)
        else:
            counts[status] += 1
    generated = Counter(module_of(k) for k in merged if k.startswith(prefixes))  # tried or not
    for module, counts in per_module.items():
        counts["generated"] = generated[module]
    total: Counter[str] = Counter()
    print(
        f"{'module':32} {'killed':>7} {'survived':>9} {'untested':>9} {'equiv.':>7} {'score':>7} {'tried':>11}"
    )
    for module, counts in sorted(per_module.items()):
        total.update(counts)
        print(_line(module, counts))
    print(_line("all", total))
    if wrongly_equivalent:
        print(
            f"\n{len(wrongly_equivalent)} mutants listed in EQUIVALENT were killed (counted as killed; remove them):"
        )
        for name in wrongly_equivalent:
            print(f"  {name}")
    if survivors:
        print(f"\n{len(survivors)} mutants not killed (`mutmut show NAME` prints the change):")
        for name in survivors:
            print(f"  {name}  [{statuses[name]}]")
    return 0


def _line(label: str, c: Counter[str]) -> str:
    tried = c["killed"] + c["survived"] + c["untested"]
    score = f"{100 * c['killed'] / tried:.1f}%" if tried else "-"
    done = tried + c["equivalent"]
    return (
        f"{label:32} {c['killed']:7d} {c['survived']:9d} {c['untested']:9d} {c['equivalent']:7d} {score:>7} "
        f"{done:>5d}/{c['generated']:<5d}"
    )


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
