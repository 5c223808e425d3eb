"""Figures of the mouth (Chapter 6): waveforms, spectra with the LPC
envelope and the requested formants, the KLGLOTT88 pulse, the vowels in the F1–F2 plane, and the
formant-validation errors. Each helper takes ``ax=None`` and returns what it drew."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Ellipse

from amd.speech.lpc import DEFAULT_PREEMPHASIS, default_order, lpc, lpc_formants
from amd.speech.mouth import DEFAULT_FS, FORMANT_NAMES, HL_NAMES, klglott88_flow
from amd.core.validation import check_array, check_real

__all__ = ["format_vowel_axes", "plot_waveform", "plot_spectrum", "plot_glottal_pulse", "plot_vowel_plane",
           "plot_formant_errors", "FORMANT_COLORS"]

#: One colour per formant F1–F4, shared by every figure of the chapter.
FORMANT_COLORS = ("tab:red", "tab:orange", "tab:green", "tab:purple")


def _ax(ax: Axes | None) -> Axes:
    return plt.gca() if ax is None else ax


def _formant_values(formants: Any) -> list[float]:
    """Requested F1.. from a mapping of HL names, a length-10 HL vector or a list of formants."""
    if formants is None:
        return []
    if isinstance(formants, Mapping):
        return [float(formants[n]) for n in FORMANT_NAMES if n in formants]
    values = np.asarray(formants, dtype=float).ravel()
    if len(values) == len(HL_NAMES):
        return values[1:5].tolist()
    return values.tolist()


def plot_waveform(signal: Any, fs: int = DEFAULT_FS, ax: Axes | None = None, start: float = 0.0,
                  duration: float | None = None, **line_kw: Any) -> list[Any]:
    """The samples against time in ms, from ``start`` for ``duration`` seconds (default all)."""
    ax = _ax(ax)
    x = check_array("signal", signal, shape=(None,))
    fs = check_real("fs", fs, low=0.0, low_open=True)
    first = int(round(check_real("start", start, low=0.0) * fs))
    last = len(x) if duration is None else first + int(round(check_real("duration", duration,
                                                                         low=0.0) * fs))
    t = 1e3 * np.arange(first, min(last, len(x))) / fs
    lines = ax.plot(t, x[first:last], lw=line_kw.pop("lw", 0.8), **line_kw)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("amplitude")
    return lines


def plot_spectrum(signal: Any, fs: int = DEFAULT_FS, ax: Axes | None = None, formants: Any = None,
                  order: int | None = None, steady: tuple[float, float] = (0.25, 0.75),
                  frame_duration: float = 0.04, max_frequency: float = 5000.0,
                  measure: bool = True) -> dict[str, Any]:
    """Spectrum of one frame from the middle of the steady part, its LPC envelope and the formants.

    The frame is Hamming-windowed; the LPC model (:func:`amd.speech.lpc.lpc`, pre-emphasis 0.97) is
    drawn with the pre-emphasis divided out, :math:`G / |A(e^{j\\omega})\\,(1 - 0.97 e^{-j\\omega})|`,
    so that it lies on the spectrum (both are energies of the same windowed frame). Dashed
    vertical lines mark the requested formants (``formants``: HL mapping, HL vector or list of
    Hz); crosses mark the formants measured over the steady part by :func:`amd.speech.lpc.lpc_formants`.

    Returns
    -------
    dict
        ``spectrum``, ``envelope`` (Line2D), ``requested`` (list of Line2D), ``measured`` (Line2D or
        None) and ``measured_hz`` (the measured frequencies).
    """
    ax = _ax(ax)
    x = check_array("signal", signal, shape=(None,))
    order = default_order(fs) if order is None else order
    n = int(round(frame_duration * fs))
    centre = int(0.5 * (steady[0] + steady[1]) * len(x))
    first = max(0, min(len(x) - n, centre - n // 2))
    frame = x[first:first + n]
    if len(frame) < n or not np.any(frame):
        raise ValueError("signal must hold a non-silent frame of frame_duration in its steady part")
    nfft = 1 << int(np.ceil(np.log2(4 * n)))
    freq = np.fft.rfftfreq(nfft, 1.0 / fs)
    power = np.abs(np.fft.rfft(frame * np.hamming(n), nfft)) ** 2
    a, error = lpc(frame, order)
    w = np.exp(-2j * np.pi * freq / fs)
    model = error / np.abs(np.polyval(a[::-1], w) * (1.0 - DEFAULT_PREEMPHASIS * w)) ** 2
    tiny = 1e-30
    band = freq <= max_frequency
    drawn: dict[str, Any] = {}
    (drawn["spectrum"],) = ax.plot(freq[band], 10 * np.log10(power[band] + tiny), color="0.6", lw=0.8,
                                   label="spectrum (Hamming, one frame)")
    (drawn["envelope"],) = ax.plot(freq[band], 10 * np.log10(model[band] + tiny), color="k", lw=1.5,
                                   label=f"LPC envelope (order {order})")
    drawn["requested"] = []
    requested = _formant_values(formants)
    for k, f in enumerate(requested):  # one legend entry for all of them (colours as elsewhere)
        label = (f"requested F1–F{len(requested)}" if len(requested) > 1 else "requested F1") if k == 0 else "_nolegend_"
        drawn["requested"].append(ax.axvline(f, color=FORMANT_COLORS[k % 4], ls="--", lw=1, label=label))
    drawn["measured"], drawn["measured_hz"] = None, None
    if measure:
        hz = lpc_formants(x, fs, order=order, steady=steady, frame_duration=frame_duration).frequencies
        hz = hz[np.isfinite(hz)]
        level = 10 * np.log10(np.interp(hz, freq, model) + tiny)
        (drawn["measured"],) = ax.plot(hz, level, "kx", ms=8, mew=2, label="measured (LPC roots)")
        drawn["measured_hz"] = hz
    ax.set_xlim(0, max_frequency)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("level (dB)")
    ax.legend(fontsize="x-small", loc="upper right", labelspacing=0.3, handlelength=1.6)
    return drawn


def plot_glottal_pulse(open_quotient: float = 0.5, periods: int = 2, ax: Axes | None = None) -> dict[str, Any]:
    """KLGLOTT88 glottal flow and its derivative over ``periods`` periods (time in periods).

    The flow is :math:`\\tfrac{27}{4}\\tau^2(1-\\tau)` with :math:`\\tau = t / (OQ\\,T_0)` during the
    open phase (:func:`amd.speech.mouth.klglott88_flow`); the derivative, scaled to a peak magnitude of
    1, shows the sharp negative step at closure that excites the tract.
    """
    ax = _ax(ax)
    oq = check_real("open_quotient", open_quotient, low=0.0, high=1.0, low_open=True)
    t = np.linspace(0.0, periods, 400 * periods, endpoint=False)
    tau = (t % 1.0) / oq
    flow = klglott88_flow(tau)
    derivative = np.where(tau <= 1.0, 2.0 * tau - 3.0 * tau ** 2, 0.0)
    drawn: dict[str, Any] = {}
    (drawn["flow"],) = ax.plot(t, flow, lw=2, label="flow U (peak 1)")
    (drawn["derivative"],) = ax.plot(t, derivative, lw=1.2, label="dU/dt (scaled)")
    drawn["closure"] = [ax.axvline(k + oq, color="0.5", ls=":", lw=1) for k in range(periods)]
    ax.axhline(0.0, color="0.8", lw=0.8)
    ax.set_xlabel("time (periods T0)")
    ax.set_ylabel("amplitude")
    ax.set_title(f"KLGLOTT88, open quotient {oq:.0%}")
    ax.legend(fontsize="small")
    return drawn


def plot_vowel_plane(vowels: Mapping[str, Any], ax: Axes | None = None,
                     sds: Mapping[str, Mapping[str, float]] | None = None, n_sd: float = 1.0,
                     measured: Mapping[str, Sequence[float]] | None = None,
                     color: str = "tab:blue", label: str | None = None,
                     skip: Sequence[str] = ("a",)) -> dict[str, Any]:
    """The vowels in the F1–F2 plane, drawn as phoneticians do (F2 to the left, F1 down).

    Parameters
    ----------
    vowels : mapping
        ``vowel -> values`` with keys ``f1``, ``f2`` (HL targets or table rows).
    sds : mapping, optional
        ``vowel -> {"f1": sd, "f2": sd}``: draws axis-aligned ellipses of ``n_sd`` SDs (the tables
        give marginal SDs only).
    measured : mapping or sequence of rows, optional
        ``vowel -> (F1, F2)`` measured from sound, or the rows of
        :func:`amd.speech.mouth.formant_validation`; drawn as crosses joined to the requested point.
    skip : sequence of str
        Keys left out (the ASCII alias ``"a"`` duplicates ``"ɑ"``).

    Returns
    -------
    dict
        ``points`` (PathCollection), ``labels`` (list of Text), ``ellipses`` (list of Ellipse),
        ``measured`` (PathCollection or None), ``links`` (list of Line2D).
    """
    ax = _ax(ax)
    names = [v for v in vowels if v not in skip]
    f1 = np.array([float(vowels[v]["f1"]) for v in names])
    f2 = np.array([float(vowels[v]["f2"]) for v in names])
    drawn: dict[str, Any] = {"ellipses": [], "links": [], "measured": None}
    drawn["points"] = ax.scatter(f2, f1, color=color, s=30, zorder=3, label=label)
    drawn["labels"] = [ax.annotate(v, (x, y), textcoords="offset points", xytext=(6, 4), fontsize=12,
                                   color=color) for v, x, y in zip(names, f2, f1)]
    if sds is not None:
        for v, x, y in zip(names, f2, f1):
            if v in sds:
                e = Ellipse((x, y), 2 * n_sd * sds[v]["f2"], 2 * n_sd * sds[v]["f1"], facecolor=color,
                            alpha=0.12, edgecolor=color)
                ax.add_patch(e)
                drawn["ellipses"].append(e)
    if measured is not None and not isinstance(measured, Mapping):
        measured = _measured_from_rows(measured)
    if measured is not None:
        mx = np.array([measured[v][1] for v in names if v in measured])
        my = np.array([measured[v][0] for v in names if v in measured])
        drawn["measured"] = ax.scatter(mx, my, marker="x", color="k", s=40, zorder=4,
                                       label="measured from the sound")
        for v, x, y in zip(names, f2, f1):
            if v in measured:
                (link,) = ax.plot([x, measured[v][1]], [y, measured[v][0]], color="k", lw=0.8)
                drawn["links"].append(link)
    format_vowel_axes(ax)
    return drawn


def format_vowel_axes(ax: Axes) -> None:
    """The phonetician's F1–F2 chart: F2 growing to the left, F1 growing downwards."""
    if not ax.xaxis_inverted():
        ax.invert_xaxis()
    if not ax.yaxis_inverted():
        ax.invert_yaxis()
    ax.set_xlabel("F2 (Hz)")
    ax.set_ylabel("F1 (Hz)")


def _measured_from_rows(rows: Sequence[Mapping[str, Any]]) -> dict[str, tuple[float, float]]:
    found: dict[str, dict[str, float]] = {}
    for r in rows:
        found.setdefault(r["vowel"], {})[r["formant"]] = float(r["measured"])
    return {v: (f["F1"], f["F2"]) for v, f in found.items() if "F1" in f and "F2" in f}


def plot_formant_errors(rows: Sequence[Mapping[str, Any]], ax: Axes | None = None,
                        tolerance: float | None = 30.0) -> dict[str, Any]:
    """Measured − requested formant frequency per vowel, one bar group per vowel.

    ``rows`` are those of :func:`amd.speech.mouth.formant_validation`; ``tolerance`` draws the ±band.
    """
    ax = _ax(ax)
    vowels = list(dict.fromkeys(r["vowel"] for r in rows))
    formants = list(dict.fromkeys(r["formant"] for r in rows))
    width = 0.8 / len(formants)
    x = np.arange(len(vowels))
    drawn: dict[str, Any] = {"bars": {}, "band": None}
    for k, name in enumerate(formants):
        err = [next(r["error"] for r in rows if r["vowel"] == v and r["formant"] == name) for v in vowels]
        drawn["bars"][name] = ax.bar(x + (k - (len(formants) - 1) / 2) * width, err, width,
                                     color=FORMANT_COLORS[k % 4], label=name)
    if tolerance is not None:
        drawn["band"] = ax.axhspan(-tolerance, tolerance, color="0.9", zorder=0,
                                   label=f"±{tolerance:g} Hz")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xticks(x, vowels, fontsize=12)
    ax.set_ylabel("measured − requested (Hz)")
    ax.legend(fontsize="small", ncol=len(formants) + 1)
    return drawn
