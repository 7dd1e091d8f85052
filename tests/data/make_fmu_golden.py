"""Write ``fmu_golden.json``: derivatives and outputs of today's FMUs at seeded random points.

The golden file freezes what the two FMUs compute before the Modelica source is restyled
(issue 11), so that ``tests/test_modelica_standard.py`` can show that the rebuilt FMUs keep
the same physics under the same variable names. Run it once against FMUs built from the
source to be frozen:

    python tests/data/make_fmu_golden.py FMU_DIR [OUT.json]

``FMU_DIR`` holds ``MusculoskeletalArm.fmu`` and ``ClosedLoopReach.fmu``. Points: states
around the default posture with mixed-sign velocities, plant inputs abar in [-10, 60] N
(negative ones are clamped by the muscles), at the default parameters and at parameter sets
that move theta0, omega0, l0, c0, the link data and the controller gains. Every number is
written with ``repr`` so that it reads back bit for bit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))

from reacharm.engines.modelexchange import ModelExchange  # noqa: E402

THETA0 = np.array([0.8963487439467278, 0.9849067501929201, 0.5235987755982988])
L0 = np.array([0.12215, 0.06269, 0.13886, 0.10639, 0.35992, 0.26021, 0.25092, 0.20821, 0.31863])


def vec(name: str, values) -> dict[str, float]:
    return {f"{name}[{i + 1}]": float(v) for i, v in enumerate(values)}


def plant_parameter_sets(defaults: dict[str, float]) -> dict[str, dict[str, float]]:
    """Named parameter overrides of the plant FMU (FMI names)."""
    rng = np.random.default_rng(11)
    moved = {
        **vec("theta0", [0.7, 1.3, 0.4]), **vec("omega0", [0.5, -1.0, 2.0]),
        **vec("l0", 1.1 * L0), "c0": 0.35, **vec("L", [0.30, 0.28, 0.16]),
    }
    # every parameter scaled by its own factor: catches a parameter wired to the wrong place
    scaled = {n: v * float(rng.uniform(0.9, 1.1)) for n, v in defaults.items()}
    scaled.update(vec("omega0", [-0.3, 0.8, -1.5]))
    return {"default": {}, "moved": moved, "scaled": scaled}


def closed_loop_parameter_sets() -> dict[str, dict[str, float]]:
    return {
        "default": {},
        "short_damped": {
            **vec("xd", [-0.20, 0.40]), "k": 12.0, **vec("ke", np.linspace(5.0, 25.0, 9)), "zeta": 1.0,
            **vec("theta0", [0.7, 1.3, 0.4]), **vec("l0", 0.95 * L0), "c0": 0.3,
        },
        "stiff": {
            **vec("xd", [0.10, 0.45]), "k": 30.0, **vec("ke", np.full(9, 8.0)), "zeta": 0.5,
            **vec("theta0", [1.0, 0.9, 0.6]), **vec("l0", 1.05 * L0), "c0": 0.15,
        },
    }


def points(n: int, nu: int, seed: int):
    """n (state, input) pairs: theta0 +- 0.6 rad, omega in [-3, 3] rad/s, abar in [-10, 60] N."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = np.r_[THETA0 + rng.uniform(-0.6, 0.6, 3), rng.uniform(-3.0, 3.0, 3)]
        u = rng.uniform(-10.0, 60.0, nu)
        yield x, u


def evaluate(fmu: Path, parameter_sets: dict[str, dict[str, float]], n_default: int, n_other: int, seed: int) -> dict:
    with ModelExchange(fmu) as me:
        out = {
            "states": me.state_names,
            "inputs": me.input_names,
            "outputs": me.output_names,
            "parameter_defaults": {n: float(me.variables[n].start) for n in me.parameter_names},
            "cases": [],
        }
        for k, (name, parameters) in enumerate(parameter_sets.items()):
            me.reset(parameters)
            case = {"name": name, "parameters": parameters, "initial_state": me.initial_state().tolist(),
                    "x": [], "u": [], "derivatives": [], "y": []}
            n = n_default if name == "default" else n_other
            for x, u in points(n, len(me.input_names), seed + k):
                case["x"].append(x.tolist())
                case["u"].append(u.tolist())
                case["derivatives"].append(me.derivatives(x, u).tolist())
                y = me.outputs(x, u)
                case["y"].append([y[m] for m in me.output_names])
            out["cases"].append(case)
    return out


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    fmu_dir = Path(argv[1])
    target = Path(argv[2]) if len(argv) == 3 else Path(__file__).with_name("fmu_golden.json")
    with ModelExchange(fmu_dir / "MusculoskeletalArm.fmu") as me:
        plant_defaults = {n: float(me.variables[n].start) for n in me.parameter_names}
    golden = {
        "about": "Derivatives and outputs of the FMUs built before issue 11; written by make_fmu_golden.py",
        "MusculoskeletalArm": evaluate(fmu_dir / "MusculoskeletalArm.fmu", plant_parameter_sets(plant_defaults), 25, 8, 100),
        "ClosedLoopReach": evaluate(fmu_dir / "ClosedLoopReach.fmu", closed_loop_parameter_sets(), 25, 8, 200),
    }
    target.write_text(json.dumps(golden, separators=(",", ":")) + "\n")
    print(f"wrote {target} ({target.stat().st_size // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
