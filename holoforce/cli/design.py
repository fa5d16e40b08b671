"""``holoforce design [SCENARIO] [--set KEY=VALUE ...] [--write]``: LMI (22) for the gains.

SCENARIO is a TOML file or the name of one in ``examples/`` (default: the paper's), as for
``holoforce run``; ``--set`` overrides keys of it (``controller.gains.gamma=0.1`` changes a
given of the design; other keys change the plant that the bounds are sampled from).


Reads the scenario's ``[controller.gains]``: ``Lambda_m``, ``gamma``, ``rho4``, ``kf`` (the
givens of Lemma 2, defaults as :class:`~holoforce.control.Gains`), ``Q`` (optional, default I)
and the bounds ``k_bar``, ``d3_bar``. When the bounds are missing they are estimated by
sampling the scenario's true plant against its nominal model
(:func:`holoforce.control.estimate_bounds`) over the box the desired motion q1d(t) sweeps, widened
by ``--margin``. It prints the designed K, Pm, Λf beside the scenario's, the conditions
(14)–(16) for both, and the largest γ each certifies. ``--write`` puts the designed K, Pm,
Lambda_f (and the bounds used) into the file's ``[controller.gains]`` table, editing it as a
TOML document (tomlkit keeps every other key, table and comment) and writing it atomically
(:mod:`holoforce.atomic`).

Examples::

    holoforce design paper_two_link
    holoforce design paper_two_link --set controller.gains.gamma=0.1
    holoforce design my_scenario.toml --k-bar 15 --d3-bar 95 --write
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import tomlkit

from ..atomic import write_text
from ..exceptions import GainError, HoloforceError, ScenarioError
from .options import add_scenario_arguments, overrides_of

if TYPE_CHECKING:  # pragma: no cover  (imported where used: `design --help` loads no cvxpy)
    from ..control import Gains
    from ..control.design import DesignResult

#: The bounds an estimate gives (k̄, d̄3 of (14), (15); sup d4 for km; δ of (13)).
BOUNDS = ("k_bar", "d3_bar", "d4_bar", "delta")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scenario_arguments(parser)
    parser.add_argument(
        "--write",
        action="store_true",
        help="write the designed K, Pm, Lambda_f (and k_bar, d3_bar) into the file",
    )
    parser.add_argument("--k-bar", type=float, help="k̄ of (14) (overrides the file)")
    parser.add_argument("--d3-bar", type=float, help="d̄3 of (15) (overrides the file)")
    parser.add_argument(
        "--lmi-margin",
        type=float,
        default=1.0,
        help="μ in P − γ²Q ⪰ μI (default 1)",
    )
    parser.add_argument(
        "--margin",
        type=float,
        default=0.1,
        help="widening (rad) of the q1 box swept by q1d when estimating k̄, d̄3 (default 0.1)",
    )
    parser.add_argument(
        "--samples", type=int, default=200, help="(q1, t) samples for the bounds (default 200)"
    )
    parser.add_argument(
        "--over-set",
        action="store_true",
        help="estimate k̄, d̄3 as the worst over the scenario's [uncertainty_set] (not at its "
        "one plant)",
    )


def read_gains_table(path: Path) -> tuple[str, dict]:
    """The file's text and its ``[controller.gains]`` table (ScenarioError if unreadable)."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    table = data.get("controller", {}).get("gains")
    if not isinstance(table, dict):
        raise ScenarioError(f"{path}: key 'controller.gains': a table of gains is required")
    return text, table


def _estimate(scenario, gains: Gains, margin: float, samples: int):
    """k̄, d̄3 (and the sizes) sampled from the scenario's true plant and nominal model."""
    from ..tuning.bounds import scenario_bounds

    return scenario_bounds(scenario, gains, margin=margin, samples=samples)


def _estimate_over_set(scenario, gains: Gains, margin: float, samples: int):
    """k̄, d̄3 as the worst over the scenario's [uncertainty_set] (sampled, then searched)."""
    from ..tuning.bounds import bounds_over_set

    uset = scenario.uncertainty_set.resolve(scenario)
    b = bounds_over_set(scenario, uset, gains, samples=samples, margin=margin, seed=uset.seed)
    for name, x in b.bounds.items():
        print(f"  {name} = {x.value:.6g} over the set ({x.how})")
    return b, b.n1, b.m


def _scenario_sizes(path: Path, overrides, gains: Gains, *, bounds_given: bool):
    """(n − m, m) of the scenario with the gains checked against them (:func:`_check_sizes`);
    for a file that is not a whole scenario (a gains table), with both bounds given: the
    gains' own sizes, unchecked against a robot (a note says so)."""
    from ..scenario import load_scenario

    try:
        scenario = load_scenario(path, overrides=overrides)
    except ScenarioError as exc:
        if not bounds_given:
            raise
        print(f"note: the gains' sizes are not checked against a robot ({exc})")
        return _gain_sizes(gains)
    return _check_sizes(path, scenario, gains)


def _gain_sizes(gains: Gains) -> tuple[int | None, int | None]:
    """(n − m, m) as the gains given as vectors or matrices fix them."""
    given = gains.given_sizes()
    return given.get("n1"), given.get("m")


def _check_sizes(path: Path, scenario, gains: Gains) -> tuple[int, int]:
    """(n − m, m) of the scenario's robot and constraint, and the gains checked against them
    (each matrix gain by its size role, as ``Gains`` declares it; r is not the design's)."""
    from ..simulation.simulate import nominal_problem

    robot, constraint = nominal_problem(scenario)
    n1, m = robot.nv - constraint.m, constraint.m
    sizes = {"n1": n1, "m": m, "e": 2 * n1 + 2 * m}
    for name, role in type(gains).size_roles().items():
        arr = getattr(gains, name)
        size = sizes.get(role)
        if size is not None and arr is not None and np.ndim(arr) > 0 and np.shape(arr)[0] != size:
            raise ScenarioError(
                f"{path}: key 'controller.gains.{name}': expected a scalar s (s·I), {size} "
                f"numbers (a diagonal) or a {size}×{size} matrix, got size {np.shape(arr)[0]}: "
                f"robot {robot.name!r} with constraint {constraint.name!r} has n = {robot.nv}, "
                f"m = {m}, n − m = {n1}"
            )
    return n1, m


def run(args) -> int:
    from ..control import Gains
    from ..control.design import design_for_gains
    from ..scenario import load_scenario, scenario_path

    path = scenario_path(args.scenario)
    if args.write and not (args.scenario and Path(args.scenario).is_file()):
        raise ScenarioError(
            f"--write edits the scenario file, and {args.scenario or path.stem!r} names the "
            f"example {path}; "
            f"copy it and give the copy's path (cp {path} my_scenario.toml)"
        )
    overrides = overrides_of(args)
    text, table = read_gains_table(path)
    prefix = "controller.gains."
    table = {**table, **{k[len(prefix) :]: v for k, v in overrides.items() if k.startswith(prefix)}}
    plant_keys = sorted(k for k in overrides if not k.startswith(prefix))
    try:
        gains = Gains.from_dict(table)
    except GainError as exc:
        raise ScenarioError(f"{path}: key 'controller.gains': {exc}") from None
    k_bar = args.k_bar if args.k_bar is not None else gains.k_bar
    d3_bar = args.d3_bar if args.d3_bar is not None else gains.d3_bar
    n1, m = _scenario_sizes(path, overrides, gains, bounds_given=None not in (k_bar, d3_bar))
    if plant_keys and k_bar is not None and d3_bar is not None:
        raise ScenarioError(
            f"--set {', '.join(plant_keys)}: outside [controller.gains], a key only changes "
            "the plant that k_bar and d3_bar are sampled from, and both are given; drop it, or "
            "drop k_bar/d3_bar to estimate them"
        )
    if k_bar is None or d3_bar is None:
        print(f"{path}: k_bar/d3_bar not given: estimating them from the scenario's plant ...")
        try:
            scenario = load_scenario(path, overrides=overrides)
            _warn_partition(scenario)
            if args.over_set:
                est, n1, m = _estimate_over_set(scenario, gains, args.margin, args.samples)
            else:
                est, n1, m = _estimate(scenario, gains, args.margin, args.samples)
        except HoloforceError as exc:
            raise ScenarioError(
                f"{path}: cannot estimate k_bar, d3_bar from the scenario ({exc}); give them "
                "in [controller.gains] or with --k-bar/--d3-bar"
            ) from exc
        if not args.over_set:
            print(f"  {est}")
        found = {k: est[k] if args.over_set else getattr(est, k) for k in BOUNDS}
        k_bar = found["k_bar"] if k_bar is None else k_bar
        d3_bar = found["d3_bar"] if d3_bar is None else d3_bar
        d4, delta = found["d4_bar"], found["delta"]
        if d4 > gains.km:
            print(f"  note: km = {gains.km:g} < sup d4 = {d4:.4g} (Lemma 1 asks km ≥ sup d4)")
        if gains.delta is not None and delta > gains.delta:
            print(f"  note: delta = {gains.delta:g} < sampled sup‖ΔJ2‖ = {delta:.4g}")
    if (n1 is None or m is None) and gains.Q is not None and np.ndim(gains.Q) == 2:
        e = np.shape(gains.Q)[0]
        n1 = n1 if n1 is not None else (e - 2 * m) // 2 if m else None
        m = m if m is not None else (e - 2 * n1) // 2 if n1 else None
    result = design_for_gains(gains, k_bar, d3_bar, n1=n1, m=m, margin=args.lmi_margin)
    _report(path, gains, result, k_bar, d3_bar)
    if args.write:
        new_text = set_gains(text, result, k_bar, d3_bar)
        write_text(path, new_text)
        print(f"wrote K, Pm, Lambda_f, k_bar, d3_bar into {path} [controller.gains]")
    return 0


def _report(path: Path, gains: Gains, result: DesignResult, k_bar: float, d3_bar: float) -> None:
    from ..control import certify, check_conditions
    from ..control.design.plausibility import gain_warnings
    from ..tuning.certificate import GUARANTEE

    n1, m = result.inputs["n1"], result.inputs["m"]
    print(
        f"LMI (22) for {path}: Λm = {_fmt(gains.Lambda_m)}, γ = {gains.gamma:g}, "
        f"ρ4 = {gains.rho4:g}, kf = {gains.kf:g}, k̄ = {k_bar:.6g}, d̄3 = {d3_bar:.6g}"
    )
    print(result.table(gains, "scenario"))
    given = certify(gains, k_bar, d3_bar, gains.Q, n1, m)
    print(
        f"scenario gains: certified γ = {given.gamma:.6g}"
        + (f" (binding block: {given.binding_block})" if given.binding_block else "")
    )
    for c in check_conditions(gains, k_bar, d3_bar, n1, m):
        print(f"  scenario {c}")
    for warning in gain_warnings(result, gains):
        print(f"warning: {warning}")
    print(GUARANTEE)


def _warn_partition(scenario) -> None:
    """Print a warning when the scenario's partition is poorly conditioned along the motion."""
    from ..tuning.plausibility import partition_note

    note = partition_note(scenario)
    if note:
        print(f"warning: {note}")


def _fmt(x: Any) -> str:
    from ..control.design import compact

    c = compact(np.atleast_2d(np.asarray(x, dtype=float)))
    return f"{c:g}" if isinstance(c, float) else np.array2string(np.asarray(c), precision=4)


# --- writing the table back -------------------------------------------------------------------


def _toml_value(x: Any) -> float | list[list[float]]:
    """A gain as TOML writes it: a float for s·I, else the matrix as nested lists."""
    from ..control.design import compact

    c = compact(np.atleast_2d(np.asarray(x, dtype=float)))
    if isinstance(c, float):
        return round(c, 12)
    return [[round(float(v), 12) for v in row] for row in c]


def set_gains(text: str, result: DesignResult, k_bar: float, d3_bar: float) -> str:
    """``text`` with K, Pm, Lambda_f, k_bar, d3_bar set in ``[controller.gains]``.

    The file is edited as a TOML document (tomlkit): existing keys keep their place and their
    trailing comment, missing ones are added at the end of the table, every other key, table
    and comment is left as it was.
    """
    return set_gain_values(text, {**result.designed(), "k_bar": k_bar, "d3_bar": d3_bar})


def set_gain_values(text: str, values: dict[str, Any]) -> str:
    """``text`` with each of ``values`` (a gain name → its value) set in ``[controller.gains]``,
    edited as :func:`set_gains` does (``holoforce tune --write`` also sets ``gamma``)."""
    doc = tomlkit.parse(text)
    table = doc.get("controller", {}).get("gains")
    if table is None:
        raise ScenarioError("the file has no [controller.gains] table to write into")
    for key, value in values.items():
        table[key] = _toml_value(value)
    new_text = tomlkit.dumps(doc)
    _check_rewrite(text, new_text, values)
    return new_text


def _check_rewrite(old: str, new: str, values: dict) -> None:
    """The rewrite parses, sets exactly the designed values and changes nothing else."""
    a, b = tomllib.loads(old), tomllib.loads(new)
    ga = a["controller"]["gains"]
    gb = b["controller"]["gains"]
    for k, v in values.items():
        if not np.allclose(np.asarray(gb[k], dtype=float), _compact_array(v), rtol=1e-10):
            raise HoloforceError(f"internal error: {k} was not written correctly")
    rest_a = {k: v for k, v in ga.items() if k not in values}
    rest_b = {k: v for k, v in gb.items() if k not in values}
    a["controller"]["gains"] = b["controller"]["gains"] = None
    if rest_a != rest_b or a != b:
        raise HoloforceError("internal error: writing the gains changed other keys")


def _compact_array(v: Any) -> np.ndarray:
    from ..control.design import compact

    c = compact(np.atleast_2d(np.asarray(v, dtype=float)))
    return np.asarray(c, dtype=float)
