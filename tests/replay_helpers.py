"""Shared piece of the follower tests: the engine's readings replayed through the Controller."""

from __future__ import annotations

import math

import numpy as np

from hotcold.policies import Controller, Pose
from hotcold.sim import SimConfig, simulate


def replay_through_controller(cfg: SimConfig, seed: int) -> np.ndarray:
    """Drive a robot with the single-robot Controller on the engine's own readings of run
    ``seed``, assert that it takes the engine's path, and return the engine's average
    distances."""
    res = simulate(cfg, [seed], trajectories=True)
    traj = res.trajectories[(0, seed)]
    ctl = Controller(cfg.policy, cfg.radio.link_budget())
    ctl.reset(seed=seed)
    x, y, h = float(traj.robot_x[0]), float(traj.robot_y[0]), 0.0
    path = []
    for z in traj.rssi_dbm:
        path.append((x, y))
        d = ctl.step(None if np.isnan(z) else float(z), Pose(x, y, h))
        h = d.heading
        if d.move:
            x += cfg.robot_step_m * math.cos(h)
            y += cfg.robot_step_m * math.sin(h)
    np.testing.assert_allclose(np.array(path), traj[["robot_x", "robot_y"]].to_numpy(), atol=1e-9)
    return res.columns["avg_distance_m"]
