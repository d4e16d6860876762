"""From a Config to the controllers' precomputed parameters and the noise covariances."""

from __future__ import annotations

import functools

import numpy as np

from controllers import task_space
from controllers.estimation import process_noise_cov
from controllers.law import LawParams
from ipms_mj.apparatus_params import Condition
from ipms_mj.config import Config, Discretization


def beam_feedback(config: Config) -> bool:
    """Whether the agents see the beam: task.beam_feedback, "force_moment", MOVING."""
    return (config.task.beam_feedback and config.task.jacobian == task_space.FORCE_MOMENT
            and config.apparatus.condition is Condition.MOVING)


def process_cov(config: Config) -> np.ndarray:
    """Per-step process-noise covariance Q_d (2, 2) on [force, rate]."""
    noise = config.noise
    return process_noise_cov(config.trial.dt_s, noise.process_var,
                             van_loan=noise.discretization is Discretization.VAN_LOAN)


@functools.lru_cache(maxsize=16)
def law_params(config: Config) -> LawParams:
    """The law of `config` (cached: the gain recursion is run once per config)."""
    a_d, b_d = config.task.desired_matrices()
    task = config.task
    beam = (dict(row=1, kp=task.beam_kp_n_m_per_rad, kd=task.beam_kd_n_m_s_per_rad,
                 angle_sd_rad=task.beam_angle_noise_rad, rate_sd_rad_s=task.beam_rate_noise_rad_s)
            if beam_feedback(config) else None)
    return LawParams.build(
        dt_s=config.trial.dt_s,
        nstep=config.trial.nstep,
        a_d=a_d,
        b_d=b_d,
        q_task=np.array(task.q_task),
        target_force_n=task.target_force_n,
        eta=config.consensus.eta,
        adjacency=config.adjacency(),
        q_d=process_cov(config),
        measurement_var=config.noise.measurement_var,
        p0=np.array(config.estimation.p0),
        jacobian=config.task_jacobian(),
        targets=config.task_targets(),
        moment_bandwidth_ratio=task.moment_bandwidth_ratio,
        beam=beam,
    )
