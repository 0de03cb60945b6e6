"""Drive `amca.Controller` against a two-link arm and a camera written in Python (numpy).

    python examples/python/drive_plant.py [out.png]

The loop is the simulator's (spec 2.2), in Python: at each control instant t_k = k h read
q, q̇; take a camera frame when one is due (frame n at the first t_k ≥ n / f_cam); hand the
measurement to the controller, which plans the desired path from the first frame itself;
apply τ = K_a V to the plant and integrate it over [t_k, t_k + h] by RK4. Replace
`TwoLinkPlant` and `Camera` with a real robot, MuJoCo or PyBullet and the controller does
not change. The run is compared with the Rust simulation of the same scenario.

Needs the `amca` package (pip install ./crates/python), numpy and matplotlib.
"""

from __future__ import annotations

import math
import pathlib
import sys

import numpy as np

import amca

ROOT = pathlib.Path(__file__).resolve().parents[2]


class TwoLinkPlant:
    """The planar two-link arm H(q) q̈ + C(q, q̇) q̇ + D q̇ + g(q) = τ (spec 1.1), from θ."""

    def __init__(self, theta: np.ndarray, k_a: np.ndarray, substeps: int = 4) -> None:
        self.theta = np.asarray(theta, dtype=float)
        self.k_a = np.asarray(k_a, dtype=float)
        self.substeps = substeps

    def acceleration(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = H⁻¹ (τ − C q̇ − D q̇ − g), as robot_model::forward_dynamics writes it."""
        th = self.theta
        c1, c2, c12 = math.cos(q[0]), math.cos(q[1]), math.cos(q[0] + q[1])
        s2 = math.sin(q[1])
        h11, h12, h22 = th[0] + 2.0 * th[1] * c2, th[2] + th[1] * c2, th[2] + th[3]
        hs = th[1] * s2
        g2 = th[5] * c12
        n1 = -hs * (qd[1] * qd[0] + (qd[0] + qd[1]) * qd[1]) + th[6] * qd[0] + th[4] * c1 + g2
        n2 = hs * qd[0] * qd[0] + th[7] * qd[1] + g2
        r1, r2 = tau[0] - n1, tau[1] - n2
        inv = 1.0 / (h11 * h22 - h12 * h12)
        return np.array([(h22 * r1 - h12 * r2) * inv, (h11 * r2 - h12 * r1) * inv])

    def integrate(self, q: np.ndarray, qd: np.ndarray, volts: np.ndarray, h: float):
        """RK4 over one control period with the (saturated) volts held: τ = K_a V."""
        tau = self.k_a * volts
        dt = h / self.substeps
        for _ in range(self.substeps):
            k1v = self.acceleration(q, qd, tau)
            qd2 = qd + k1v * (0.5 * dt)
            k2v = self.acceleration(q + qd * (0.5 * dt), qd2, tau)
            qd3 = qd + k2v * (0.5 * dt)
            k3v = self.acceleration(q + qd2 * (0.5 * dt), qd3, tau)
            qd4 = qd + k3v * dt
            k4v = self.acceleration(q + qd3 * dt, qd4, tau)
            q = q + (qd + qd2 * 2.0 + qd3 * 2.0 + qd4) * (dt / 6.0)
            qd = qd + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0)
        return q, qd


class Camera:
    """The fixed camera of spec 1.2: y = α_λ R_φ (f_R(q) − O_C) + (u0, v0), α_λ = αλ/(λ+z)."""

    def __init__(self, cam: dict, l1: float, l2: float) -> None:
        self.alpha_lambda = cam["alpha"] * cam["lambda"] / (cam["lambda"] + cam["z"])
        c, s = math.cos(cam["phi"]), math.sin(cam["phi"])
        self.r_phi = np.array([[c, s], [s, -c]])
        self.o_c = np.array(cam["optical_center"], dtype=float)
        self.pp = np.array(cam["principal_point"], dtype=float)
        self.frame_rate = cam["frame_rate"]
        self.l1, self.l2 = l1, l2

    def project(self, q: np.ndarray) -> np.ndarray:
        """The true image feature of the arm's tip at q, px."""
        x = np.array(
            [
                self.l1 * math.cos(q[0]) + self.l2 * math.cos(q[0] + q[1]),
                self.l1 * math.sin(q[0]) + self.l2 * math.sin(q[0] + q[1]),
            ]
        )
        return self.r_phi @ (x - self.o_c) * self.alpha_lambda + self.pp


def drive(scenario="", overrides=None):
    """Runs `amca.Controller` on the Python plant for the scenario's duration.

    Returns a dict of numpy arrays: t, y (N × 2), y_d (N × 2), u (N × 2), q (N × 2). The
    scenario must have no noise, latency or disturbance (the plant here models none).
    """
    sc = amca.check(scenario, overrides)
    robot, rates, task = sc["robot"], sc["rates"], sc["task"]
    theta = amca.model([0.0, 0.0], [0.0, 0.0], scenario=sc)["theta"]  # the true plant's θ
    plant = TwoLinkPlant(theta, np.array(sc["amplifier"]["k_a"]), rates["plant_substeps"])
    camera = Camera(sc["camera"], robot["l1"], robot["l2"])
    ctl = amca.Controller(sc)
    h = rates["control_period"]
    steps = round(task["duration"] / h)
    q, qd = np.array(task["q0"], dtype=float), np.array(task["qd0"], dtype=float)
    frames, y, frame_time = 0, None, 0.0
    rec = {k: np.empty((steps, 2)) for k in ("y", "y_d", "u", "q")}
    t_rec = np.empty(steps)
    for k in range(steps):
        t = k * h
        if t >= frames / camera.frame_rate - 1e-9:  # a frame is due: the camera sees q now
            y, frame_time = camera.project(q), t
            frames += 1
        out = ctl.step(t, q, qd, y, frame_time)
        t_rec[k] = t
        rec["y"][k], rec["y_d"][k], rec["u"][k], rec["q"][k] = y, out["y_d"], out.volts, q
        q, qd = plant.integrate(q, qd, out.volts, h)
    rec["t"] = t_rec
    return rec


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path("drive_plant.png")
    scenario = ROOT / "scenarios" / "paper.toml"
    py = drive(scenario)
    rust = amca.run(scenario)
    dev = max(
        np.max(np.abs(py["y"][:, i] - rust[f"y{i + 1}"])) for i in range(2)
    )
    e_final = np.abs(py["y"][-1] - py["y_d"][-1])
    print(f"Python plant: final |e| = {e_final} px; max |y_python - y_rust| = {dev:.3g} px")

    t = py["t"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True, constrained_layout=True)
    for i, ax in enumerate(axes[:2]):
        ax.plot(t, py["y"][:, i], label=f"$y_{i + 1}$, Python plant", lw=1.6)
        ax.plot(t, rust[f"y{i + 1}"], ":", label=f"$y_{i + 1}$, Rust simulation", lw=1.6)
        ax.plot(t, py["y_d"][:, i], "--", label=f"$y_{{d{i + 1}}}$", lw=1)
        ax.set_ylabel(f"$y_{i + 1}$ (px)")
        ax.grid(alpha=0.3)
        ax.legend(loc="best")
    for i in range(2):
        d = np.abs(py["y"][:, i] - rust[f"y{i + 1}"])
        axes[2].semilogy(t, np.maximum(d, 1e-16), lw=1, label=f"$|y_{i + 1}$ Python $- y_{i + 1}$ Rust$|$")
    axes[2].set_ylabel("deviation (px)")
    axes[2].set_ylim(1e-16, 1e-10)
    axes[2].grid(alpha=0.3)
    axes[2].legend(loc="best")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"amca.Controller driving a numpy two-link arm (max deviation {dev:.2g} px)")
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
