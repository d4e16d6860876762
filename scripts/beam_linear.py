"""The apparatus's moment channel as a linear model: the beam-level prediction of issue 16.

Projected on the lever arms l (l.l = 0.25 m^2), the fingers' command states,
Kalman filters and the law's moment row become one channel: the moment's
command state [M, V] steps as a finger's (exact ZOH, process noise l.l Q_d),
the team measures M + v (variance l.l R) and filters it with the steady gain,
the beam turns with the true moment (I theta'' = M - c omega, inelastic stops
at +-`--stop` rad), the PD (and with `--observer` the beam observer,
`controllers.beam_observer`) sets the moment's target and estimate as the
compiled callback does. Not modelled: the contact, the fingers' inertia.
`--oracle` gives the law the true [M, V] (no estimator can do better);
`--w0`, `--w1` scale the process noise on the force and on its rate.

    .venv/bin/python scripts/beam_linear.py --ratio 4 --kp 1.05 --kd 0.203 --observer

prints one JSON line: fraction of trials with max |tilt| < 0.02 rad over 2 s
.. the end, the median max |tilt| and the tilt's RMS (rad).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from controllers.beam_observer import Observer, discretise, moment_error_intensity
from ipms_mj import config as config_mod
from ipms_mj.config import law_params, process_cov

ARMS = np.array([-0.25, -0.25, 0.25, 0.25])
INERTIA = 0.015017
"""The model's beam about its hinge, kg m^2."""
DAMPING = 0.01
"""The pivot's damping, N m s/rad."""


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ratio", type=float, default=1.0)
    parser.add_argument("--kp", type=float, default=0.0657)
    parser.add_argument("--kd", type=float, default=0.0508)
    parser.add_argument("--observer", action="store_true")
    parser.add_argument("--oracle", action="store_true")
    parser.add_argument("--stop", type=float, default=0.1)
    parser.add_argument("--w0", type=float, default=1.0)
    parser.add_argument("--w1", type=float, default=1.0)
    parser.add_argument("--trials", type=int, default=64)
    parser.add_argument("--duration", type=float, default=23.0)
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args()


def main() -> None:  # noqa: PLR0914 (one loop, its states named)
    """Simulate and print the JSON line."""
    args = _parse()
    cfg = config_mod.from_dict(config_mod.parse_set(
        ["task.jacobian=force_moment", "apparatus.condition=moving",
         f"task.moment_bandwidth_ratio={args.ratio}"]))
    law = law_params(cfg)
    dt, l2 = law.dt_s, float(ARMS @ ARMS)
    g, gain = law.tasks[1].feedback, law.gains[-1]
    packed = law.beam.packed
    phi_d, gam_d = packed[3:7].reshape(2, 2), packed[7:9]
    gamma_d, half_bp = packed[9], packed[10:12]
    q = moment_error_intensity(dt, process_cov(cfg), cfg.noise.measurement_var, ARMS)
    obs = Observer.build(inertia_kg_m2=INERTIA, damping_n_m_s_per_rad=DAMPING,
                         stiffness_n_m_per_rad=0.0, dt_s=dt, angle_sd_rad=0.005,
                         rate_sd_rad_s=0.05, intensity=q, feedback_gain=float(g[0]), arms_m=ARMS,
                         stops_rad=(-args.stop, args.stop))
    beam_phi, beam_gamma, _ = discretise(np.array([[0.0, 1.0], [0.0, -DAMPING / INERTIA]]),
                                         np.array([0.0, 1.0 / INERTIA]), np.zeros(2), dt)
    f, b = np.array([[1.0, dt], [0.0, 1.0]]), np.array([0.5 * dt * dt, dt])
    chol = np.linalg.cholesky(process_cov(cfg) * l2)
    r_sd = np.sqrt(cfg.noise.measurement_var * l2)
    nt, rng = args.trials, np.random.default_rng(args.seed)
    state, prior, zd = np.zeros((nt, 2)), np.zeros((nt, 2)), np.zeros((nt, 2))
    beam, x = np.zeros((nt, 2)), np.zeros((nt, 3))
    band = obs.packed[19:21]
    peak, square, count = np.zeros(nt), 0.0, 0
    for k in range(int(round(args.duration / dt))):
        moment = state[:, 0].copy()
        post = prior + np.outer(moment + r_sd * rng.standard_normal(nt) - prior[:, 0], gain)
        angle = beam[:, 0] + 0.005 * rng.standard_normal(nt)
        rate = beam[:, 1] + 0.05 * rng.standard_normal(nt)
        if args.observer:
            held = x[:, 2].copy()
            x += np.c_[angle - x[:, 0], rate - x[:, 1]] @ obs.gain.T
            stopped = (x[:, 0] < band[0]) | (x[:, 0] > band[1])
            x[stopped, 2] = held[stopped]  # at a stop d is held (`kernels.beam_observe_trial`)
            angle, rate = x[:, 0], x[:, 1]
        target = -(args.kp * angle + args.kd * rate)
        a = gamma_d * target + zd @ half_bp + g[0] * post[:, 0] + g[1] * post[:, 1]
        zd = zd @ phi_d.T + np.outer(target, gam_d)
        if args.oracle:
            a += g[0] * (moment - post[:, 0]) + g[1] * (state[:, 1] - post[:, 1])
        elif args.observer:
            a += g[0] * x[:, 2]
        if args.observer:
            x = x @ obs.phi.T + np.outer(post[:, 0], obs.gamma)
        prior = post @ f.T + np.outer(a, b)
        beam = beam @ beam_phi.T + np.outer(moment, beam_gamma)
        hit = np.abs(beam[:, 0]) > args.stop
        beam[hit, 1] = 0.0
        beam[:, 0] = np.clip(beam[:, 0], -args.stop, args.stop)
        noise = rng.standard_normal((nt, 2)) @ chol.T
        state = state @ f.T + np.outer(a, b) + noise * np.array([args.w0, args.w1])
        if k * dt >= 2.0:
            peak = np.maximum(peak, np.abs(beam[:, 0]))
            square, count = square + float(np.sum(beam[:, 0] ** 2)), count + nt
    print(json.dumps({"args": vars(args), "level_fraction": float(np.mean(peak < 0.02)),
                      "median_max_tilt_rad": float(np.median(peak)),
                      "tilt_rms_rad": float(np.sqrt(square / count))}), flush=True)


if __name__ == "__main__":
    main()
