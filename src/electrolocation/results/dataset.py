"""Time series of a run as an :class:`xarray.Dataset` (written as ``trajectories.nc``)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..navigate.trajectories import Trajectories

__all__ = ["trajectories_dataset"]


def trajectories_dataset(trajectories: Trajectories, attrs: dict) -> xr.Dataset:
    """The time series as an :class:`xarray.Dataset` with units.

    Parameters
    ----------
    trajectories : Trajectories
        A simulated or rig run.
    attrs : dict
        Global attributes (scenario, seed, version, creation time).

    Returns
    -------
    xarray.Dataset
        Dimensions ``time``, ``trajectory`` and ``receptor``; units as attributes. Always
        with ``sigma_y`` and ``sigma_theta``, the estimator's standard deviations: NaN for
        an estimator that reports none (static WFI), before its first estimate and after a
        trajectory stopped.
    """
    dims = ("time", "trajectory")
    sigma = trajectories.uncertainty
    if sigma is None:
        sigma = np.full((*trajectories.estimates.shape[:2], 2), np.nan)
    data = {
        "x": (dims, trajectories.poses[..., 0], {"units": "m"}),
        "y": (dims, trajectories.poses[..., 1], {"units": "m"}),
        "theta": (dims, trajectories.poses[..., 2], {"units": "rad"}),
        "lateral": (dims, trajectories.states[..., 0],
                    {"units": "m", "long_name": "actual relative lateral state"}),
        "heading": (dims, trajectories.states[..., 1],
                    {"units": "rad", "long_name": "actual relative heading state"}),
        "lateral_estimate": (dims, trajectories.estimates[..., 0], {"units": "m"}),
        "heading_estimate": (dims, trajectories.estimates[..., 1], {"units": "rad"}),
        "sigma_y": (dims, sigma[..., 0], {
            "units": "m", "long_name": "standard deviation of the lateral estimate "
            "(the estimator's own; NaN: none reported)"}),
        "sigma_theta": (dims, sigma[..., 1], {
            "units": "rad", "long_name": "standard deviation of the heading estimate "
            "(the estimator's own; NaN: none reported)"}),
        "command": (dims, trajectories.commands, {"units": "rad/s"}),
        "clearance": (dims, trajectories.clearance, {"units": "m"}),
        "collided": (("trajectory",), trajectories.collided.astype(np.int8)),
    }
    if trajectories.images is not None:
        data["image"] = ((*dims, "receptor"), trajectories.images, {"units": "V"})
    return xr.Dataset(
        data, coords={"time": ("time", trajectories.time, {"units": "s"})}, attrs=attrs
    )
