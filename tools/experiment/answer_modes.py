#!/usr/bin/env python3
"""The paper's experiment in both answer modes side by side.

Reads the JSON of `dq-lab experiment --answer MODE --dt DT --json FILE` for MODE in
on_arrival, ahead and prints, per sample time, the medians and p-values of every metric in
both modes and how far ahead moved them, then the special cases and the apparent stiffness.

    tools/experiment/answer_modes.sh           # runs the four experiments, then this
    tools/experiment/answer_modes.py DIR       # DIR holds inproc-{on_arrival,ahead}-{dt}.json
"""
import json
import sys
from pathlib import Path

ALPHA = 0.05


def load(directory, mode, dt):
    return json.loads((directory / f"inproc-{mode}-{dt}.json").read_text())


def main():
    directory = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    for dt in ["0.005", "0.001"]:
        on, ahead = load(directory, "on_arrival", dt), load(directory, "ahead", dt)
        print(f"\n== dt = {float(dt) * 1e3:g} ms: medians (ACLog / ACIm), Wilcoxon p, change ahead vs on arrival")
        print(f"{'metric':<22} {'ACLog on':>11} {'ACLog ahead':>11} {'move':>8}  {'ACIm on':>11} {'ACIm ahead':>11} {'move':>8}  {'p on':>9} {'p ahead':>9}")
        for key, m_on in on["statistical"]["metrics"].items():
            m_ah = ahead["statistical"]["metrics"][key]
            move = lambda a, b: (b - a) / a * 100 if a else float("nan")
            print(
                f"{key:<22} {m_on['aclog_median']:>11.4e} {m_ah['aclog_median']:>11.4e} {move(m_on['aclog_median'], m_ah['aclog_median']):>+7.2f}%"
                f"  {m_on['acim_median']:>11.4e} {m_ah['acim_median']:>11.4e} {move(m_on['acim_median'], m_ah['acim_median']):>+7.2f}%"
                f"  {m_on['p_value']:>9.2e} {m_ah['p_value']:>9.2e}"
            )
        print(f"{'case':<6}{'law':<7}{'|e(T)| on':>12}{'|e(T)| ahead':>14}{'settle on':>11}{'settle ahead':>14}")
        for c_on, c_ah in zip(on["special_cases"], ahead["special_cases"]):
            for law in ["aclog", "acim"]:
                a, b = c_on[law], c_ah[law]
                s = lambda v: "-" if v is None else f"{v:.2f}"
                print(
                    f"{c_on['case']:<6}{law:<7}{a['final_error_norm']:>12.4e}{b['final_error_norm']:>14.4e}"
                    f"{s(a['settling_time_s']):>11}{s(b['settling_time_s']):>14}"
                )
        s_on, s_ah = on["stiffness"], ahead["stiffness"]
        print(
            f"stiffness: worst error {s_on['worst_relative_error'] * 100:.3f} % on arrival, "
            f"{s_ah['worst_relative_error'] * 100:.3f} % ahead (within tolerance: {s_on['within_tolerance']}, {s_ah['within_tolerance']})"
        )
        conclusions = [
            ("discrepancy ACLog < ACIm at p < 0.05", lambda d: all(
                d["statistical"]["metrics"][k]["p_value"] < ALPHA
                and d["statistical"]["metrics"][k]["aclog_median"] < d["statistical"]["metrics"][k]["acim_median"]
                for k in ["discrepancy_integral", "discrepancy_max", "discrepancy_mean"])),
        ]
        for name, check in conclusions:
            print(f"{name}: on arrival {check(on)}, ahead {check(ahead)}")


if __name__ == "__main__":
    main()
