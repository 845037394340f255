#!/usr/bin/env python3
"""MuJoCo anchor for adpsim's speed (docs/performance.md, "Against MuJoCo").

Runs, in one process tree pinned to one core:
  1. MuJoCo's bare physics of the arm and plate, Euler, at the scenario's control period, 20 s, through
     `mujoco.rollout`, replaying as open-loop controls the torques adpsim's
     analytic closed loop applied (so MuJoCo moves the arm the same way and
     meets the plate); the best of --repeats. Two arms (--arm):
       paper: the paper's arm and plate (the MJCF below: Table 1's two 0.5 m /
              5 kg rods, the 2 cm ball at the tip, the plate on a slide with
              G_E = 1 N/m, C_E = 0.1 N s/m), adpsim's paper scenario;
       arm7:  urdf/arm7.urdf as MuJoCo reads it (fingers fixed, as adpsim
              locks them), the 1 cm tool ball the only shape that touches,
              the table of scenarios/arm7_table.toml on a slide along its
              normal (G_E, C_E of the scenario, weightless as on Rapier),
              gravity on, 7 motors bounded by the URDF's efforts;
  2. `cargo bench --bench anchor` (benches/anchor.rs): adpsim's closed loop
     and plant-only stepping on both plants, the best of --repeats;
  3. MuJoCo again (a drift of the machine between 1 and 3 shows).
Prints the ratios the issue on speed sets targets for, each plant alone
against MuJoCo, and where each closed loop's time goes per step (the plant,
the controller on the run's own states, the loop around them):
  - analytic closed loop / MuJoCo bare physics      (target < 0.5)
  - Rapier closed loop / MuJoCo bare physics        (target < 3)
  - Rapier closed loop / Rapier plant-only stepping (target < 1.05)

Needs `pip install mujoco numpy`. Usage, from the repository root:
  python3 benches/anchors/mujoco_anchor.py [--arm paper|arm7] [--repeats 5] [--core 0] [--json out.json]
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import tomllib

import mujoco
import numpy as np
from mujoco import rollout

# The paper's arm (urdf/two_link_planar.urdf) and plate (x0 = 0.0367 m, the
# ball of radius r = 0.02 m touches the face at x0 - r; plate mass 1e-4 kg as
# rapier.plate_mass; 2 cm thick, |y| <= 1.5 m, |z| <= 0.2 m as on Rapier).
X0, R = 0.0367, 0.02
FACE = X0 - R
# The control period of scenarios/paper.toml (the built-in default): MuJoCo
# steps at it too, one step per replayed torque row.
with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scenarios", "paper.toml"), "rb") as _f:
    DT = tomllib.load(_f)["timing"]["control_period"]
MJCF = f"""
<mujoco model="paper_arm_and_plate">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{DT}" integrator="Euler" gravity="0 0 -9.81"/>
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

# The 7-joint arm's table: the plate's half extents along (n, t1, t2), as
# Rapier's (2 cm thick, 1.5 m by 0.2 m), its mass as rapier.plate_mass.
PLATE_HALF = [0.01, 1.5, 0.2]
PLATE_MASS = 1e-4
ARM7_SCENARIO = "scenarios/arm7_table.toml"
# Open-loop torques alone let the 7-joint arm drift off adpsim's path under
# gravity (it never meets the table, and ends 3.7 rad off): a joint servo on
# adpsim's angles keeps it within 0.03 rad of the path (the table met at
# 5.2 s rather than 4.2 s: on the slow approach the servo's lag holds the
# tool about 1 cm high), at a cost MuJoCo's actuator stage pays anyway (the
# bare rollout's time moved by < 5 % with it). N·m/rad, N·m·s/rad.
SERVO_KP, SERVO_DAMPING = 100.0, 5.0


def arm7_model(root, servo=(SERVO_KP, SERVO_DAMPING)):
    """urdf/arm7.urdf and the table of scenarios/arm7_table.toml, as MuJoCo
    reads them; also the scenario's q0 and the table's (point, normal).
    Controls: adpsim's torque on each joint's motor, then, with `servo`'s
    gain kp > 0, adpsim's joint angle on a position servo (`kp (q_adp − q)`,
    and joint damping, which Euler integrates implicitly)."""
    with open(os.path.join(root, ARM7_SCENARIO), "rb") as f:
        sc = tomllib.load(f)
    with open(os.path.join(root, "urdf", "arm7.urdf")) as f:
        urdf = f.read()
    # adpsim locks the joints off the chain to the tool (the fingers) at 0.
    spec = mujoco.MjSpec.from_string(urdf.replace('type="prismatic"', 'type="fixed"'))
    # The URDF's <inertial> only: with "auto", MuJoCo gives the inertial-less
    # tool link its spheres' mass (55 g more on link 7).
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = sc.get("timing", {}).get("control_period", DT)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.gravity = sc["robot"]["gravity"]
    for g in spec.geoms:
        g.contype, g.conaffinity = 0, 0
    # The tool's ball (the URDF's one sphere, 1 cm) is the only shape that
    # touches, as with robot.link_collisions off.
    balls = [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE]
    assert len(balls) == 1 and abs(balls[0].size[0] - 0.01) < 1e-12, balls
    balls[0].contype, balls[0].conaffinity = 1, 2
    balls[0].friction = [0, 0, 0]
    n = np.array(sc["surface"]["normal"], float)
    n /= np.linalg.norm(n)
    point = np.array(sc["surface"]["point"], float)
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, n)  # the box's z along n: its z half extent is the thickness
    # As on Rapier, the plate's face lies the ball's radius behind the
    # surface's: the ball's centre (the tip point of law (48)) meets the face.
    plate = spec.worldbody.add_body(name="plate", pos=point - (0.01 + PLATE_HALF[0]) * n, quat=quat)
    plate.gravcomp = 1.0
    plate.add_joint(name="slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1],
                    stiffness=sc["surface"].get("stiffness", 1.0),
                    damping=sc["surface"].get("damping", 0.1))
    plate.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[PLATE_HALF[1], PLATE_HALF[2], PLATE_HALF[0]],
                   friction=[0, 0, 0], contype=2, conaffinity=1)
    plate.mass, plate.inertia = PLATE_MASS, [1e-5, 1e-5, 1e-5]
    plate.explicitinertial = True
    efforts = [87, 87, 87, 87, 12, 12, 12]  # the URDF's <limit effort>, joints 1-7
    for j, e in enumerate(efforts):
        a = spec.add_actuator(target=f"joint{j + 1}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gear[0] = 1.0
        a.ctrllimited = True
        a.ctrlrange = [-e, e]
    kp, damping = servo
    if kp > 0:
        for j in range(7):
            a = spec.add_actuator(target=f"joint{j + 1}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.gear[0] = 1.0
            a.gainprm[0] = kp
            a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            a.biasprm[:3] = [0.0, -kp, 0.0]
        for jt in spec.joints:
            if jt.name.startswith("joint"):
                jt.damping = [damping, 0.0, 0.0]
    model = spec.compile()
    # The same arm: at q0 the tool is where the scenario's reference starts,
    # x_start along n from the task origin (the scenario gives 4 digits).
    data = mujoco.MjData(model)
    data.qpos[:7] = sc["robot"]["q0"]
    mujoco.mj_kinematics(model, data)
    start = np.array(sc["reference"]["origin"]) + sc["reference"]["x_start"] * n
    ball = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE][0]
    assert np.linalg.norm(data.geom_xpos[ball] - start) < 1e-3, (data.geom_xpos[ball], start)
    return model, sc["robot"]["q0"], point, n


def mujoco_time(model, data, q0, controls, repeats):
    """Best wall time of `repeats` 20 s rollouts from q0, s."""
    mujoco.mj_resetData(model, data)
    data.qpos[: len(q0)] = q0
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


def paper_model():
    """The paper's arm and plate (MJCF above), checked against the closed
    form of its inertia at q0."""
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
    return model, Q0, np.array([X0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])


def first_touch(model, traj):
    """When MuJoCo's ball first touches the plate under the replayed
    controls, s ("never" if it does not): a check that it met the plate."""
    data = mujoco.MjData(model)
    for k in range(traj.shape[1]):
        data.qpos[:] = traj[0, k, 1 : 1 + model.nq]
        mujoco.mj_fwdPosition(model, data)
        if data.ncon > 0:
            return f"{(k + 1) * model.opt.timestep:.3f} s"
    return "never"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", choices=["paper", "arm7"], default="paper")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--core", type=int, default=0)
    ap.add_argument("--json", help="also write the numbers here")
    a = ap.parse_args()

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    if a.arm == "paper":
        model, q0, point, n = paper_model()
        adp_args, contact = [], "4.20 s"
    else:
        model, q0, point, n = arm7_model(root)
        adp_args, contact = ["--scenario", ARM7_SCENARIO], "4.20 s"
    data = mujoco.MjData(model)
    with tempfile.TemporaryDirectory() as tmp:
        torques = os.path.join(tmp, "torques.txt")
        angles = os.path.join(tmp, "angles.txt")
        cmd = ["cargo", "bench", "--bench", "anchor", "--", *adp_args, "--repeats"]
        # Build outside the timed part, on every core; then one core for all.
        subprocess.run(["cargo", "bench", "--bench", "anchor", "--no-run"], cwd=root, check=True)
        os.sched_setaffinity(0, {a.core})  # the children inherit it
        # MuJoCo replays adpsim's torques: a first pass of one repeat writes them.
        subprocess.run(cmd + ["1", "--torques", torques, "--angles", angles], cwd=root, check=True,
                       capture_output=True)
        controls = np.loadtxt(torques)
        q_adp = np.loadtxt(angles)
        if a.arm == "arm7":
            controls = np.hstack([controls, q_adp])
        before, traj = mujoco_time(model, data, q0, controls, a.repeats)
        res = subprocess.run(cmd + [str(a.repeats)], cwd=root, check=True, capture_output=True, text=True)
        after, _ = mujoco_time(model, data, q0, controls, a.repeats)
    adp, ours = {}, {}
    for line in res.stdout.splitlines():
        if line.startswith("anchor "):
            _, name, secs = line.split()
            adp[name] = float(secs)
        elif line.startswith("model "):
            _, name, *values = line.split()
            ours[name] = np.array([float(v) for v in values])
    # The same arm: MuJoCo's M(q0) and G(q0) against adpsim's (two
    # implementations of CRBA and RNEA from the same URDF).
    nq = len(q0)
    data.qpos[:] = 0.0
    data.qpos[:nq] = q0
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    m_mj = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, m_mj)
    assert np.allclose(m_mj[:nq, :nq].ravel(), ours["M_q0"], rtol=0, atol=1e-9), (m_mj, ours["M_q0"])
    assert np.allclose(data.qfrc_bias[:nq], ours["G_q0"], rtol=0, atol=1e-9), (data.qfrc_bias, ours["G_q0"])
    # adpsim's closed loop touches when the reference reaches the face.
    touch = first_touch(model, traj)
    nq = q_adp.shape[1]
    # MuJoCo's angles after step k against adpsim's at the start of step k + 1.
    off = float(np.abs(traj[0, :-1, 1 : 1 + nq] - q_adp[1:]).max())
    mj = min(before, after)
    ratios = {
        "analytic_closed_loop_over_mujoco": adp["closed_loop/analytic"] / mj,
        "rapier_closed_loop_over_mujoco": adp["closed_loop/rapier"] / mj,
        "rapier_closed_loop_over_plant_only": adp["closed_loop/rapier"] / adp["plant_only/rapier"],
        "analytic_closed_loop_over_plant_only": adp["closed_loop/analytic"] / adp["plant_only/analytic"],
        "analytic_plant_only_over_mujoco": adp["plant_only/analytic"] / mj,
        "rapier_plant_only_over_mujoco": adp["plant_only/rapier"] / mj,
    }
    # Where the closed loop's time goes, per control step (20 s of them): the
    # plant, the controller on the run's own states, and the loop around
    # them (sensor, record, summary).
    steps = controls.shape[0]
    split = {}
    for p in ("analytic", "rapier"):
        plant, both, closed = (adp[f"{w}/{p}"] for w in ("plant_only", "with_controller", "closed_loop"))
        split[p] = {"plant_us": plant / steps * 1e6, "controller_us": (both - plant) / steps * 1e6,
                    "loop_us": (closed - both) / steps * 1e6, "loop_over_plant": (closed - both) / plant}
    print(f"arm: {a.arm}; machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, pinned to core {a.core}")
    print(f"mujoco {mujoco.__version__}: bare physics 20 s  {before * 1e3:.1f} ms before, {after * 1e3:.1f} ms after; "
          f"the ball first touches the plate at {touch} (adpsim's closed loop: {contact}); "
          f"its joint angles at most {off:.3g} rad from adpsim's")
    for k, v in adp.items():
        print(f"adpsim {k:24s} {v * 1e3:.1f} ms")
    print("| ratio | value | target |")
    print("|---|---|---|")
    print(f"| analytic closed loop / MuJoCo | {ratios['analytic_closed_loop_over_mujoco']:.2f} | < 0.5 |")
    print(f"| Rapier closed loop / MuJoCo | {ratios['rapier_closed_loop_over_mujoco']:.2f} | < 3 |")
    print(f"| Rapier closed loop / Rapier plant only | {ratios['rapier_closed_loop_over_plant_only']:.3f} | < 1.05 |")
    print(f"| analytic closed loop / analytic plant only | {ratios['analytic_closed_loop_over_plant_only']:.3f} | — |")
    print(f"| analytic plant only / MuJoCo | {ratios['analytic_plant_only_over_mujoco']:.2f} | — |")
    print(f"| Rapier plant only / MuJoCo | {ratios['rapier_plant_only_over_mujoco']:.2f} | — |")
    print(f"MuJoCo's bare step: {mj / steps * 1e6:.2f} µs")
    print("| per control step | plant | controller | loop (sensor, record, summary) | loop / plant |")
    print("|---|---|---|---|---|")
    for p, v in split.items():
        print(f"| {p} | {v['plant_us']:.2f} µs | {v['controller_us']:.2f} µs | {v['loop_us']:.2f} µs | {v['loop_over_plant'] * 100:.1f} % |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"arm": a.arm, "mujoco_s": [before, after], "adpsim_s": adp, "ratios": ratios, "per_step": split,
                       "mujoco_version": mujoco.__version__, "mujoco_touch": touch,
                       "mujoco_max_angle_off_rad": off}, f, indent=1)


if __name__ == "__main__":
    sys.exit(main())
