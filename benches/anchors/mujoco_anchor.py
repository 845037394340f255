#!/usr/bin/env python3
"""MuJoCo anchor for adpsim's speed (docs/performance.md, "Against MuJoCo").

Runs, in one process tree pinned to one core:
  1. MuJoCo's bare physics of the paper's arm and plate (the MJCF below:
     Table 1's two 0.5 m / 5 kg rods, the 2 cm ball at the tip, the plate on
     a slide with G_E = 1 N/m, C_E = 0.1 N s/m), Euler, 1 ms, 20 s, through
     `mujoco.rollout`, replaying as open-loop controls the torques adpsim's
     analytic closed loop applied (so MuJoCo moves the arm the same way and
     meets the plate); the best of --repeats;
  2. `cargo bench --bench anchor` (benches/anchor.rs): adpsim's closed loop
     and plant-only stepping on both plants, the best of --repeats;
  3. MuJoCo again (a drift of the machine between 1 and 3 shows).
Prints the ratios the issue on speed sets targets for:
  - analytic closed loop / MuJoCo bare physics      (target < 0.5)
  - Rapier closed loop / MuJoCo bare physics        (target < 3)
  - Rapier closed loop / Rapier plant-only stepping (target < 1.05)

Needs `pip install mujoco numpy`. Usage, from the repository root:
  python3 benches/anchors/mujoco_anchor.py [--repeats 5] [--core 0] [--json out.json]
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import mujoco
import numpy as np
from mujoco import rollout

# The paper's arm (urdf/two_link_planar.urdf) and plate (x0 = 0.0367 m, the
# ball of radius r = 0.02 m touches the face at x0 - r; plate mass 1e-4 kg as
# rapier.plate_mass; 2 cm thick, |y| <= 1.5 m, |z| <= 0.2 m as on Rapier).
X0, R = 0.0367, 0.02
FACE = X0 - R
MJCF = f"""
<mujoco model="paper_arm_and_plate">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link1">
      <joint name="joint1" type="hinge" axis="0 0 1" range="-3.14159 3.14159"/>
      <inertial pos="0.25 0 0" mass="5" diaginertia="0.0015625 0.10416666666666667 0.10416666666666667"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1" range="-3.14159 3.14159"/>
        <inertial pos="0.25 0 0" mass="5" diaginertia="0.0015625 0.10416666666666667 0.10416666666666667"/>
        <geom name="ball" type="sphere" size="{R}" pos="0.5 0 0" mass="0" friction="0 0 0" contype="1" conaffinity="2"/>
      </body>
    </body>
    <body name="plate" pos="{FACE - 0.01} 0 0">
      <joint name="slide" type="slide" axis="1 0 0" stiffness="1" damping="0.1"/>
      <inertial pos="0 0 0" mass="1e-4" diaginertia="1e-5 1e-5 1e-5"/>
      <geom name="plate" type="box" size="0.01 1.5 0.2" friction="0 0 0" contype="2" conaffinity="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor joint="joint1" gear="1" ctrllimited="true" ctrlrange="-6 6"/>
    <motor joint="joint2" gear="1" ctrllimited="true" ctrlrange="-6 6"/>
  </actuator>
</mujoco>
"""
Q0 = [0.08211, 1.897]


def mujoco_time(model, data, controls, repeats):
    """Best wall time of `repeats` 20 s rollouts from q0, s."""
    mujoco.mj_resetData(model, data)
    data.qpos[:2] = Q0
    mujoco.mj_forward(model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    ctrl = controls[None, :, :]
    best = float("inf")
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out, _ = rollout.rollout(model, data, state[None, :], ctrl)
        best = min(best, time.perf_counter() - t)
    return best, out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--core", type=int, default=0)
    ap.add_argument("--json", help="also write the numbers here")
    a = ap.parse_args()

    model = mujoco.MjModel.from_xml_string(MJCF)
    data = mujoco.MjData(model)
    # The same arm: MuJoCo's joint-space inertia at q0 against the closed
    # form of two uniform rods (M11 = 2 I + m l^2 (1/4 + 1 + 1/4 + cos q2)…).
    data.qpos[:2] = Q0
    mujoco.mj_forward(model, data)
    m_mj = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, m_mj)
    m, l, i = 5.0, 0.5, 0.10416666666666667
    c2 = np.cos(Q0[1])
    m11 = 2 * i + m * l * l * (0.25 + 1 + 0.25 + c2)
    m12 = i + m * l * l * (0.25 + 0.5 * c2)
    m22 = i + m * l * l * 0.25
    assert np.allclose(m_mj[:2, :2], [[m11, m12], [m12, m22]], rtol=1e-9), m_mj

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with tempfile.TemporaryDirectory() as tmp:
        torques = os.path.join(tmp, "torques.txt")
        cmd = ["cargo", "bench", "--bench", "anchor", "--", "--repeats", str(a.repeats), "--torques", torques]
        # Build outside the timed part, on every core; then one core for all.
        subprocess.run(["cargo", "bench", "--bench", "anchor", "--no-run"], cwd=root, check=True)
        os.sched_setaffinity(0, {a.core})  # the children inherit it
        # MuJoCo replays adpsim's torques: a first pass of one repeat writes them.
        subprocess.run(cmd[:6] + ["1", "--torques", torques], cwd=root, check=True, capture_output=True)
        controls = np.loadtxt(torques)
        before, traj = mujoco_time(model, data, controls, a.repeats)
        res = subprocess.run(cmd, cwd=root, check=True, capture_output=True, text=True)
        after, _ = mujoco_time(model, data, controls, a.repeats)
    adp = {}
    for line in res.stdout.splitlines():
        if line.startswith("anchor "):
            _, name, secs = line.split()
            adp[name] = float(secs)
    # Where MuJoCo's arm went under the same torques: the ball's first touch
    # of the plate (adpsim's closed loop touches at 4.20 s); a check that the
    # replay made MuJoCo meet the plate too. FULLPHYSICS state: time, qpos…
    q1, q2 = traj[0, :, 1], traj[0, :, 2]
    ball_x = 0.5 * np.cos(q1) + 0.5 * np.cos(q1 + q2)
    touched = np.nonzero(ball_x <= X0)[0]
    touch = f"{(touched[0] + 1) * 1e-3:.3f} s" if touched.size else "never"
    mj = min(before, after)
    ratios = {
        "analytic_closed_loop_over_mujoco": adp["closed_loop/analytic"] / mj,
        "rapier_closed_loop_over_mujoco": adp["closed_loop/rapier"] / mj,
        "rapier_closed_loop_over_plant_only": adp["closed_loop/rapier"] / adp["plant_only/rapier"],
        "analytic_closed_loop_over_plant_only": adp["closed_loop/analytic"] / adp["plant_only/analytic"],
    }
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, pinned to core {a.core}")
    print(f"mujoco {mujoco.__version__}: bare physics 20 s  {before * 1e3:.1f} ms before, {after * 1e3:.1f} ms after; ball first touches the plate at {touch}")
    for k, v in adp.items():
        print(f"adpsim {k:24s} {v * 1e3:.1f} ms")
    print("| ratio | value | target |")
    print("|---|---|---|")
    print(f"| analytic closed loop / MuJoCo | {ratios['analytic_closed_loop_over_mujoco']:.2f} | < 0.5 |")
    print(f"| Rapier closed loop / MuJoCo | {ratios['rapier_closed_loop_over_mujoco']:.2f} | < 3 |")
    print(f"| Rapier closed loop / Rapier plant only | {ratios['rapier_closed_loop_over_plant_only']:.3f} | < 1.05 |")
    print(f"| analytic closed loop / analytic plant only | {ratios['analytic_closed_loop_over_plant_only']:.3f} | — |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"mujoco_s": [before, after], "adpsim_s": adp, "ratios": ratios,
                       "mujoco_version": mujoco.__version__, "mujoco_touch": touch}, f, indent=1)


if __name__ == "__main__":
    sys.exit(main())
