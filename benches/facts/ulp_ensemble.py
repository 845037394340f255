#!/usr/bin/env python3
"""Judge a change that moves the last bits on the paper run's facts.

Runs a scenario (the paper's by default) from 2K+1 starts whose last
joint angle differs from the scenario's robot.q0 by k units in the last
place (k = -K..K, a perturbation far below any physical meaning) on each
plant, and prints each fact's range over the ensemble: chatter, contact
transitions, first contact, steady penetration, tracking RMS in contact,
cost (9), |w(T)|, the task's verdict. A change that moves the last bits is
adopted when the ranges keep the facts (docs/performance.md, section 5).

    cargo build --release
    python3 benches/facts/ulp_ensemble.py [--scenario scenarios/paper.toml] [--k 10]
        [--period 0.0005] [--plants analytic,rapier]
"""
import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(ROOT, "target", "release", "adpsim")


def nudged(x, k):
    bits = struct.unpack("<q", struct.pack("<d", x))[0] + k
    return struct.unpack("<d", struct.pack("<q", bits))[0]


def run(scenario, plant, q0, period, out):
    cmd = [BIN, "run", scenario, "--plant", plant, "--out", out,
           "--set", "robot.q0=[%s]" % ", ".join(repr(v) for v in q0),
           "--set", "output.plots=false"]
    if period is not None:
        cmd += ["--set", "timing.control_period=%r" % period]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default=os.path.join(ROOT, "scenarios", "paper.toml"))
    ap.add_argument("--k", type=int, default=10)
    ap.add_argument("--period", type=float, default=None)
    ap.add_argument("--plants", default="analytic,rapier")
    a = ap.parse_args()
    with open(a.scenario, "rb") as f:
        q0 = tomllib.load(f).get("robot", {}).get("q0")
    if not q0:
        sys.exit("%s: [robot] q0 is not set; the ensemble nudges a given start" % a.scenario)
    facts = {
        "chattering starts (> 1 % of A)": lambda s: int(
            max(c / l for c, l in zip(s["command_chatter_nm"], s["torque_limit_nm"])) > 0.01),
        "contact transitions": lambda s: s["contact_transitions"],
        "first contact, s": lambda s: s["contact_onset_s"],
        "steady penetration, m": lambda s: s["steady_penetration_m"],
        "tracking RMS x, m": lambda s: s["tracking_rms_m"][0],
        "tracking RMS y, m": lambda s: s["tracking_rms_m"][1],
        "cost (9)": lambda s: s["cost_admittance"],
        "|w(T)|": lambda s: s["weights_norm_final"],
        "task": lambda s: s["task"],
    }
    with tempfile.TemporaryDirectory() as tmp:
        for plant in a.plants.split(","):
            rows = []
            for k in range(-a.k, a.k + 1):
                q = q0[:-1] + [nudged(q0[-1], k)]
                rows.append(run(a.scenario, plant, q, a.period, os.path.join(tmp, "%s_%d" % (plant, k))))
            print("%s, %d starts:" % (plant, len(rows)))
            for name, f in facts.items():
                v = [f(s) for s in rows]
                if name.startswith("chattering"):
                    print("  %-32s %d" % (name, sum(v)))
                elif isinstance(v[0], str):
                    print("  %-32s %s" % (name, sorted(set(v))))
                else:
                    print("  %-32s %.6g .. %.6g (spread %.2g)" % (name, min(v), max(v), max(v) - min(v)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
