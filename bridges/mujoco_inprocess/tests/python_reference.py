"""The Python bridge's side of the equivalence tests (tests/equivalence.rs).

Reads one JSON request on stdin, drives `stride_mujoco.sim.Sim` (the bridge's
own model construction, stepping and State conversion), and prints one JSON
object: a list of States. Floats are written as `repr` strings, which parse
back to the same f64 bit for bit (Rust's `str::parse::<f64>` is correctly
rounded), so the Rust test sees exactly what Python computed.

Request: {"robot": DIR, "fixed_base": bool, "initial_q": [..] | null,
          "control_dt": float | null, "pushes": [..],
          "set_state": {"qpos": [..], "qvel": [..]} | null,   # then mj_forward
          "command": {"tau_ff", "q_des", "qd_des", "kp", "kd": [..], "mode": 0|1} | null,
          "steps": N}
Output: {"states": [state after setup (or set_state), after step 1, ..., after step N]}
"""

import json
import sys

import mujoco
import numpy as np

from stride_mujoco import wire
from stride_mujoco.sim import Push, Sim


def floats(a):
    return [repr(float(x)) for x in np.asarray(a, dtype=np.float64).ravel()]


def dump(st):
    return {
        "q": floats(st.q), "v": floats(st.v), "tau": floats(st.tau),
        "imu_quat": floats(st.imu_quat), "gyro": floats(st.gyro), "accel": floats(st.accel),
        "contact_active": [bool(x) for x in st.contact_active], "contact_force": floats(st.contact_force),
        "tick": int(st.tick), "seq": int(st.seq), "stamp": repr(float(st.stamp)), "schema": str(int(st.schema)),
    }


def main():
    req = json.load(sys.stdin)
    pushes = [Push(float(p["at_s"]), tuple(float(f) for f in p["force_n"]), float(p["duration_s"]), p["body"])
              for p in req.get("pushes", [])]
    sim = Sim(req["robot"], control_dt=req.get("control_dt"), fixed_base=bool(req.get("fixed_base")),
              initial_q=req.get("initial_q"), pushes=pushes)
    if req.get("set_state"):
        sim.data.qpos[:] = [float(x) for x in req["set_state"]["qpos"]]
        sim.data.qvel[:] = [float(x) for x in req["set_state"]["qvel"]]
        mujoco.mj_forward(sim.model, sim.data)
    cmd = None
    if req.get("command"):
        c = req["command"]
        arr = lambda k: np.array([float(x) for x in c[k]])  # noqa: E731
        cmd = wire.Command(arr("tau_ff"), arr("q_des"), arr("qd_des"), arr("kp"), arr("kd"), mode=int(c.get("mode", 0)))
    states = [dump(sim.state(seq=0))]
    for k in range(int(req.get("steps", 0))):
        sim.step(cmd)
        states.append(dump(sim.state(seq=k + 1)))
    json.dump({"states": states, "mujoco": mujoco.__version__, "nq_model": int(sim.model.nq)}, sys.stdout)


if __name__ == "__main__":
    main()
