"""Figures of rig runs: one reading through the signal chain (Figures 5.3–5.4), phase timing."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..hardware.signal import SignalChain, lowpass
from ._style import new_figure

__all__ = ["reading_figure", "timing_figure"]


def reading_figure(example: dict, chain: SignalChain, channel: int = 0) -> Figure:
    """Raw and filtered samples of one channel with the fitted sine (Figures 5.3 and 5.4).

    Parameters
    ----------
    example : dict
        A reading as kept in :attr:`RigResult.example`: ``samples`` ``(m, N)`` (V),
        ``sample_rate`` (Hz), optional ``time_offsets`` ``(m,)`` (s) and the ``reading``.
    chain : SignalChain
        The chain that processed it (cut-off, compensation, skipped transient).
    channel : int, default 0
        Receptor channel to show.

    Returns
    -------
    Figure
        The figure, time in ms.
    """
    samples = np.asarray(example["samples"])[channel]
    fs = example["sample_rate"]
    offsets = example.get("time_offsets")
    t = np.arange(samples.size) / fs + (0.0 if offsets is None else float(offsets[channel]))
    figure = new_figure(10.0, 4.0)
    ax = figure.subplots()
    ax.plot(1e3 * t, samples, lw=0.6, color="0.6", label="raw")
    if chain.cutoff is not None:
        ax.plot(1e3 * t, lowpass(samples, fs, chain.cutoff), lw=1.0, color="C0",
                label=f"low-pass {chain.cutoff:g} Hz")
    fit = example["reading"].fit
    # the compensated fit describes the receptor; undo the filter gain to overlay the data
    from ..hardware.signal import lowpass_response

    response = (lowpass_response(fit.frequency[channel], fs, chain.cutoff)
                if chain.cutoff is not None and chain.compensate else 1.0)
    shown = fit.amplitude[channel] * np.abs(response) * np.cos(
        2 * np.pi * fit.frequency[channel] * t + fit.phase[channel] + np.angle(response)
    ) + fit.offset[channel]
    ax.plot(1e3 * t, shown, lw=1.2, color="C3", ls="--",
            label=f"sine fit (RMS {1e3 * fit.rms[channel]:.2f} mV)")
    ax.axvline(1e3 * chain.skipped / fs, color="0.4", lw=0.8, ls=":", label="fit starts")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel(f"receptor {channel} (V)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("one reading: raw, filtered, fitted")
    return figure


def timing_figure(per_iteration: list[dict]) -> Figure:
    """Milliseconds per phase for every iteration, stacked (from ``RigResult.per_iteration``).

    Parameters
    ----------
    per_iteration : list of dict
        Seconds per phase (``stop``, ``acquire``, ``process``, ``start``, ``move``) of each
        iteration; a missing phase counts as 0.

    Returns
    -------
    Figure
        The stacked bars.
    """
    phases = ("stop", "acquire", "process", "start", "move")
    figure = new_figure(10.0, 4.0)
    ax = figure.subplots()
    count = len(per_iteration)
    bottom = np.zeros(count)
    for phase in phases:
        values = 1e3 * np.array([row.get(phase, 0.0) for row in per_iteration])
        ax.bar(np.arange(count), values, bottom=bottom, width=1.0, label=phase, lw=0)
        bottom += values
    ax.set_xlabel("iteration")
    ax.set_ylabel("time (ms)")
    ax.legend(fontsize=8, ncol=len(phases))
    ax.set_title("operation sequence: time per phase")
    ax.grid(alpha=0.3, axis="y")
    return figure
