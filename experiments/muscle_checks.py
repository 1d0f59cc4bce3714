"""The muscle's figures of docs/results.md §18: the unit against OpenSim 4.6, the 2 ms fibre
step against a 0.1 ms one on each of Geyer's units, and the passive drop's energy ledger.

    python -m experiments.muscle_checks          # about 4 minutes; OpenSim from the dev extra

It reuses the tests' rigs (tests/test_muscle*.py), whose limits hold these figures.
"""

from __future__ import annotations

from amputee_gym.muscle import FirstOrderActivation, GeyerHerr2010, MuscleTendonUnit
from tests import opensim_oracle as oracle
from tests.test_muscle import fixed_step_error
from tests.test_muscle_element import drop
from tests.test_muscle_opensim import CASES, DT, METABOLICS, MUSCLE, T_END, deviations, ours

#: Geyer's units: F_max [N], l_opt [m], v_max [l_opt/s], l_slack [m] (Thatte & Geyer's
#: BodyMechParams.m, lines 196–241)
GEYER_UNITS = {"SOL": (4000, 0.04, 6, 0.26), "TA": (800, 0.06, 12, 0.24), "GAS": (1500, 0.05, 12, 0.40),
               "VAS": (6000, 0.08, 12, 0.23), "HAM": (3000, 0.10, 12, 0.31), "GLU": (1500, 0.11, 12, 0.13),
               "HFL": (2000, 0.11, 12, 0.10)}


def opensim_rows() -> list[str]:
    rows = []
    runs = [(case, MUSCLE | {"pennation_angle_at_optimal": pen}, length, exc, MUSCLE | {"pennation_angle_at_optimal": pen})
            for case, (length, exc, pen) in CASES.items()]
    length, exc, _ = CASES["sine_step"]
    runs.append(("sine_step, rigid tendon", MUSCLE | {"ignore_tendon_compliance": True}, length, exc,
                 MUSCLE | {"ignore_tendon_compliance": True}))
    runs.append(("sine_step, ours with l_opt × 1.05", MUSCLE, length, exc,
                 MUSCLE | {"optimal_fiber_length": 1.05 * MUSCLE["optimal_fiber_length"]}))
    for name, theirs_muscle, length, exc, our_muscle in runs:
        theirs = oracle.run_dgf_mtu(theirs_muscle, length, exc, T_END, DT, metabolics=METABOLICS)
        d = deviations(ours(our_muscle, length, exc), theirs, theirs_muscle)
        rows.append(f"| {name} | {d['activation']:.1e} | {d['fiber_length_per_lopt']:.1e} | "
                    f"{d['tendon_force_per_fmax']:.1e} | {d['metabolic_per_peak']:.1e} |")
    return rows


def fixed_step_rows() -> list[str]:
    rows = []
    for name, (F, l_opt, v_max, l_slack) in GEYER_UNITS.items():
        cells = []
        for h in (0.002, 0.001, 0.0005):
            mtu = MuscleTendonUnit(F, l_opt, l_slack, max_contraction_velocity=v_max, curves=GeyerHerr2010(),
                                   activation=FirstOrderActivation(0.01), fiber_damping=0.01)
            e = fixed_step_error(mtu, h, 0.0001)
            cells.append(f"{100 * e['tendon_force_per_fmax']:.2f} / {100 * e['fiber_length_per_lopt']:.2f}")
        rows.append(f"| {name} | {F} | {l_opt} | {l_slack} | " + " | ".join(cells) + " |")
    return rows


def drop_rows() -> list[str]:
    rows = []
    for rigid, dt in [(False, h) for h in (0.002, 0.0005, 0.0001)] + [(True, h) for h in (0.002, 0.0005, 0.0001)]:
        d = drop(dt, rigid=rigid)
        rows.append(f"| {'rigid' if rigid else 'compliant'} | {1000 * dt:g} | {d['drop']:.3f} | {d['ledger']:.4f} ({100 * d['ledger'] / d['drop']:.2f} %) | "
                    f"{d['skeleton']:.1e} | {d['metabolic']:.3f} |")
    return rows


def main() -> None:
    print("| case | activation | fibre length / l_opt | tendon force / F_max | metabolic rate / peak |")
    print("|---|---|---|---|---|")
    print("\n".join(opensim_rows()))
    print()
    print("| unit | F_max [N] | l_opt [m] | l_slack [m] | 2 ms | 1 ms | 0.5 ms |")
    print("|---|---|---|---|---|---|---|")
    print("\n".join(fixed_step_rows()))
    print()
    print("| tendon | step [ms] | drop [J] | ledger error [J] | skeleton's balance [J] | metabolic [J] |")
    print("|---|---|---|---|---|---|")
    print("\n".join(drop_rows()))


if __name__ == "__main__":
    main()
