"""The estimators on the multibody plant (docs/results.md, "On a multibody plant").

Runs the paper's closed loop (PD alone, every estimator observing the same run) on the analytic
plant and on the MuJoCo plant with lumped and with uniform forearms, and prints

- how large the part of the true ζ is that eq. (1) does not explain: ζ_u = τ − (M θ̈ + C θ̇ + G
  + τ_F) along the recorded motion (zero on the analytic plant up to its integration error);
- each estimator's MSE (eq. 38) per joint, and their ranking on each plant;
- the cost of a simulated second on each plant.

    python scripts/mujoco_study.py [--duration 5] [--out study.json]

Needs MuJoCo (pip install 'deltaest[mujoco]').
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import deltaest as de

PLANTS = {
    "analytic": {},
    "mujoco, lumped": {"kind": "mujoco", "forearm": "lumped"},
    "mujoco, uniform": {"kind": "mujoco", "forearm": "uniform"},
}


def unmodelled(run: de.SimulationResult) -> np.ndarray:
    """ζ_u,k = τ_{k−1} − (M θ̈_k + C θ̇_k + G + τ_F(θ̇_k)) for k ≥ 1, with θ̈_k = (τ_{k−1} − ζ_k)/Ī
    (how ζ is defined, eq. 2): the part of ζ that the model of eq. (1) leaves out."""
    robot, friction = de.DeltaRobot(), de.Friction()
    inertia = robot.nominal_inertia
    out = np.zeros((run.t.size - 1, 3))
    for k in range(1, run.t.size):
        tau = run.tau[k - 1]
        th, w = run.theta[k], run.dtheta[k]
        dd = (tau - run.zeta[k]) / inertia
        model = (
            robot.mass_matrix(th) @ dd
            + robot.coriolis(th, w) @ w
            + robot.gravity(th)
            + friction.torque(w)
        )
        out[k - 1] = tau - model
    return out


def jdot_cost(seconds: float, substeps: int) -> list[dict]:
    """Open loop, one torque sequence (G(θ0) plus 1 N·m sines): the lumped MuJoCo plant against
    eq. (1) by the same RK4 steps, with and without the J̇ q̇ term, at three constraint time
    constants."""
    from deltaest.mujoco_plant import MujocoPlant, analytic_angles

    dt, theta0 = 1e-3, np.array([0.1, -0.2, 0.3])
    t = np.arange(int(round(seconds / dt))) * dt
    taus = de.DeltaRobot().gravity(theta0) + np.sin(
        2 * np.pi * np.outer(t, [1.0, 1.3, 0.7]) + [0.0, 1.0, 2.0]
    )
    reference = analytic_angles(theta0, taus, dt, substeps)
    rows = []
    for timeconst in (0.0, 2e-3, 2e-2):
        for jdot in (True, False):
            config = de.PlantConfig(
                kind="mujoco", mujoco_substeps=substeps, jdot=jdot,
                constraint_timeconst=timeconst,
            )
            plant = MujocoPlant(de.DeltaParams(), de.FrictionParams(), dt, config)
            plant.set_state(theta0, np.zeros(3))
            err, gap = 0.0, 0.0
            for k, u in enumerate(taus):
                plant.step(u)
                err = max(err, float(np.abs(plant.theta - reference[k + 1]).max()))
                gap = max(gap, plant.constraint_violation())
            rows.append({
                "timeconst": timeconst or 2 * dt / substeps, "jdot": jdot,
                "mujoco_adds_jdot": plant.mujoco_adds_jdot, "max_dtheta": err, "max_gap": gap,
                "motion": float(np.abs(reference - theta0).max()),
            })
    return rows


def rms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(x**2, axis=0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--substeps", type=int, default=None,
                        help="plant.mujoco_substeps (default: PlantConfig's)")
    parser.add_argument("--jdot-seconds", type=float, default=2.0,
                        help="length of the open-loop J̇q̇ runs (0: skip them)")
    parser.add_argument("--out", default=None, help="write the numbers as JSON here")
    args = parser.parse_args()
    substeps = args.substeps or de.PlantConfig().mujoco_substeps

    results = {}
    for name, plant in PLANTS.items():
        start = time.process_time()
        if plant:
            plant = {**plant, "mujoco_substeps": substeps}
        run = de.simulate({"duration": args.duration, "plant": plant})
        cpu = time.process_time() - start
        zu = unmodelled(run)
        mse = run.mse()
        results[name] = {
            "cpu_per_simulated_second": cpu / args.duration,
            "zeta_rms": rms(run.zeta).tolist(),
            "unmodelled_rms": rms(zu).tolist(),
            "unmodelled_max": np.abs(zu).max(axis=0).tolist(),
            "mse": {k: v.tolist() for k, v in mse.items()},
            "ranking": sorted(mse, key=lambda k: float(np.mean(mse[k]))),
            "evaluations_per_sample": run.plant_evaluations / max(run.t.size - 1, 1),
        }

    f3 = lambda v: " / ".join(f"{x:.3g}" for x in v)  # noqa: E731
    print(f"paper trajectory, PD alone, {args.duration:g} s, seed 1 (joints 1/2/3)\n")
    print("| plant | RMS ζ [N·m] | RMS ζ_u [N·m] | max ζ_u [N·m] | CPU per simulated s |")
    print("|---|---|---|---|---|")
    for name, r in results.items():
        print(
            f"| {name} | {f3(r['zeta_rms'])} | {f3(r['unmodelled_rms'])} | "
            f"{f3(r['unmodelled_max'])} | {r['cpu_per_simulated_second']:.2f} s |"
        )
    estimators = list(next(iter(results.values()))["mse"])
    print("\nMSE of eq. (38) [(N·m)²], joints 1/2/3\n")
    print("| plant | " + " | ".join(e.upper() for e in estimators) + " | ranking (mean MSE) |")
    print("|---" * (len(estimators) + 2) + "|")
    for name, r in results.items():
        cells = " | ".join(f3(r["mse"][e]) for e in estimators)
        print(f"| {name} | {cells} | {' < '.join(e.upper() for e in r['ranking'])} |")
    jdot = jdot_cost(args.jdot_seconds, substeps) if args.jdot_seconds > 0 else []
    if jdot:
        print(f"\nJ̇q̇: open loop {args.jdot_seconds:g} s, lumped, against eq. (1) by the same RK4 "
              f"({substeps} steps per sample; MuJoCo adds J̇q̇ itself: "
              f"{jdot[0]['mujoco_adds_jdot']}); motion {jdot[0]['motion']:.3f} rad\n")
        print("| constraint time constant | with J̇q̇: max abs Δθ, max gap "
              "| without: max abs Δθ, max gap |")
        print("|---|---|---|")
        for with_, without in zip(jdot[::2], jdot[1::2]):
            print(f"| {with_['timeconst'] * 1e3:g} ms | {with_['max_dtheta']:.2g} rad, "
                  f"{with_['max_gap']:.2g} m | {without['max_dtheta']:.2g} rad, "
                  f"{without['max_gap']:.2g} m |")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"duration": args.duration, "substeps": substeps, "plants": results,
                       "jdot": jdot}, f, indent=2)


if __name__ == "__main__":
    main()
