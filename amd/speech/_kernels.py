"""The speech layer's compiled loops: the held sounds' glottal flow and filter chain, the Levinson–Durbin
recursion, ``lfilter``'s recursion, and the roots of the LPC polynomials (the Aberth iteration).

The listener of Chapters 10–12 hears thousands of attempts, most of them one to a few dozen at a
time, and at that size the NumPy versions of the first two loops cost their calls' overhead, not their
arithmetic. They, :func:`held_flow` and :func:`linear_filter` are written here as plain loops compiled by
Numba (:func:`amd.core.compiled.compiled`: no ``fastmath``, every product and sum rounded as written,
in the order written; cached on disk; Numba imported at the first call, so that a process that hears
nothing never pays for it), with the arithmetic of the calls they replace, so their results are the
same bits (``tests/speech/test_hearing_bits.py``).

**The held sounds** (:func:`filter_held`, for :func:`amd.speech.steady.held_sounds`). A held posture's utterance is its KLGLOTT88 flow through the spectral tilt, plus the aspiration,
through the tract's sections, times the output gain and the fade-in. ``held_sounds`` used to run
these as ``scipy.signal.lfilter`` and ``sosfilt`` calls, one set per group of postures and three
calls per posture for F1–F3, about 40 µs of call overhead each for a 70 ms sound. Here the whole
chain of every posture is compiled, with the arithmetic of those calls (the sections one after
another over the whole sound, four postures at a time, whose independent recursions overlap in the
processor):

- the tilt, ``lfilter([b0], [1, a1])`` (direct form II transposed, coefficients padded to equal
  length): :math:`y_n = z_n + b_0 x_n`, :math:`z_{n+1} = x_n \\cdot 0 - y_n a_1`;
- the aspiration, added as ``y + (level · w_n) · noise_n`` with :math:`w_n` the closed-phase factor
  while the glottis is closed and voicing is on, 1 otherwise;
- each section, as ``sosfilt`` computes it: :math:`v = b_0 x + z_1`,
  :math:`z_1 \\leftarrow (b_1 x - a_1 v) + z_2`, :math:`z_2 \\leftarrow b_2 x - a_2 v` (the same
  numbers as ``lfilter`` for the sections here, which have no feed-forward part or no feedback);
- then ``· gain`` and, over the first samples, ``· fade``.

**The Levinson–Durbin recursion** (:func:`levinson_frames`, for :func:`amd.speech.lpc.levinson`):
frame by frame, order by order, the sum :math:`\\sum_{j=1}^{m-1} a_j r_{m-j}` accumulated from
:math:`j = 1` up as ``numpy.einsum`` accumulates it for these strided operands, then
:math:`k_m = -(r_m + \\Sigma) / E_{m-1}` (a silent frame's :math:`k_m = 0`), the new coefficients from the
old ones, and :math:`E_m = E_{m-1}(1 - k_m^2)`. Chapter 6.

**The roots** (:func:`aberth_roots`, for :func:`amd.speech.lpc.polynomial_roots`) are the one loop here
that is not a copy of the arithmetic it replaced: LAPACK's eigenvalues of the companion matrix
(``numpy.roots``) took about 40 % of hearing a sound. The Aberth–Ehrlich iteration (O. Aberth, *Math. Comp.* 27 (1973) 339–344; L. W. Ehrlich,
*Comm. ACM* 10 (1967) 107–108) moves all
:math:`p` estimates at once, each by

.. math::

    w_i = \\frac{N_i}{1 - N_i \\sum_{j \\ne i} 1 / (z_i - z_j)}, \\qquad N_i = P(z_i) / P'(z_i),

from a circle of radius :math:`|c_{p-1}|^{1/p}` (the roots' geometric mean modulus), each new estimate
used at once (Gauss–Seidel). An estimate is settled when :math:`|P(z_i)|` is at the rounding of its
Horner sum (:math:`4 (p+1) \\varepsilon \\sum_k |c_k| |z_i|^{p-k}`) or its step is below
``tolerance`` of its modulus with a small Newton step (not a step stalled beside another estimate).
A polynomial is found when every estimate settled within ``max_iterations`` sweeps and the roots'
sum and sum of squares are Vieta's (:math:`-c_0` and :math:`c_0^2 - 2 c_1`); the others (a zero
constant term, a silent frame's :math:`z^p`, a multiple root) are left to LAPACK by the caller. The
roots are correct to rounding, as LAPACK's are, but not the same bits: they agree to about 1e-13 of
their modulus, the formants heard to about 1e-10 Hz (``tests/speech/test_lpc.py``,
``tests/speech/test_hearing_bits.py``), about four times faster (``benchmarks/bench_hearing.py``). Each row is
computed on its own, so a sound's formants are the same bits in any batch.
"""

from __future__ import annotations

import math

import numpy as np

from amd.core.compiled import compiled

__all__ = ["aberth_roots", "filter_held", "held_flow", "levinson_frames", "linear_filter"]


def _section(b0: float, b1: float, b2: float, a1: float, a2: float, x: float, z1: float,
             z2: float) -> tuple[float, float, float]:
    """One sample of one second-order section as ``sosfilt`` runs it: the output and the new state."""
    v = b0 * x + z1
    return v, (b1 * x - a1 * v) + z2, b2 * x - a2 * v



@compiled(inlined=("_section",))
def _chain(flow: np.ndarray, open_phase: np.ndarray, tilt_b0: np.ndarray, tilt_a1: np.ndarray,
           aspiration: np.ndarray, voiced: np.ndarray, noise: np.ndarray, closed_factor: float,
           sos: np.ndarray, used: np.ndarray, gain: float, fade: np.ndarray, out: np.ndarray) -> None:
    rows, n = flow.shape
    sections = sos.shape[1]
    ramp = fade.shape[0]
    for r in range(rows):
        b0, a1 = tilt_b0[r], tilt_a1[r]
        level = aspiration[r]
        z = 0.0
        for i in range(n):  # the tilt, then the aspiration
            x = flow[r, i]
            y = z + b0 * x
            z = x * 0.0 - y * a1
            if level > 0.0:
                w = closed_factor if (voiced[r] and not open_phase[r, i]) else 1.0
                y = y + (level * w) * noise[i]
            out[r, i] = y
    # The sections, one after another over the whole sound (a cascade: the same numbers as sample by
    # sample), four rows at a time: four independent recursions keep the processor busy where one
    # waits on its own last output. A group short of four repeats its last row (the same numbers).
    for g in range(0, rows, 4):
        r0, r1, r2, r3 = g, min(g + 1, rows - 1), min(g + 2, rows - 1), min(g + 3, rows - 1)
        for s in range(sections):
            u0, u1, u2, u3 = used[r0, s], used[r1, s], used[r2, s], used[r3, s]
            if not (u0 or u1 or u2 or u3):
                continue
            p00, p01, p02, p03, p04 = sos[r0, s, 0], sos[r0, s, 1], sos[r0, s, 2], sos[r0, s, 3], sos[r0, s, 4]
            p10, p11, p12, p13, p14 = sos[r1, s, 0], sos[r1, s, 1], sos[r1, s, 2], sos[r1, s, 3], sos[r1, s, 4]
            p20, p21, p22, p23, p24 = sos[r2, s, 0], sos[r2, s, 1], sos[r2, s, 2], sos[r2, s, 3], sos[r2, s, 4]
            p30, p31, p32, p33, p34 = sos[r3, s, 0], sos[r3, s, 1], sos[r3, s, 2], sos[r3, s, 3], sos[r3, s, 4]
            y0 = y1 = y2 = y3 = 0.0  # z1 of each row's section
            w0 = w1 = w2 = w3 = 0.0  # z2
            for i in range(n):  # as sosfilt runs a section
                x0, x1, x2, x3 = out[r0, i], out[r1, i], out[r2, i], out[r3, i]
                if u0: out[r0, i], y0, w0 = _section(p00, p01, p02, p03, p04, x0, y0, w0)  # noqa: E701
                if u1: out[r1, i], y1, w1 = _section(p10, p11, p12, p13, p14, x1, y1, w1)  # noqa: E701
                if u2: out[r2, i], y2, w2 = _section(p20, p21, p22, p23, p24, x2, y2, w2)  # noqa: E701
                if u3: out[r3, i], y3, w3 = _section(p30, p31, p32, p33, p34, x3, y3, w3)  # noqa: E701
    for r in range(rows):
        for i in range(n):
            x = out[r, i] * gain
            if i < ramp:
                x = x * fade[i]
            out[r, i] = x


def filter_held(flow: np.ndarray, open_phase: np.ndarray, tilt: np.ndarray, aspiration: np.ndarray,
                voiced: np.ndarray, noise: np.ndarray, closed_factor: float, sections: np.ndarray,
                used: np.ndarray, gain: float, fade: np.ndarray) -> np.ndarray:
    """The held postures' utterances from their flows: tilt, aspiration, sections, gain and fade.

    Parameters
    ----------
    flow, open_phase : numpy.ndarray, shape (R, N)
        The glottal flow and where the glottis is open (:func:`amd.speech.steady.held_sources`).
    tilt : numpy.ndarray, shape (R, 5)
        The tilt's ``(b0, b1, b2, a1, a2)`` (only ``b0`` and ``a1`` are used: it has one pole).
    aspiration : numpy.ndarray, shape (R,)
        The aspiration level per posture.
    voiced : numpy.ndarray of bool, shape (R,)
        Whether voicing is on (then the aspiration is ``closed_factor`` times weaker while the
        glottis is closed).
    noise : numpy.ndarray, shape (N,)
        The low-passed aspiration noise.
    closed_factor : float
        The aspiration's factor in the closed phase.
    sections : numpy.ndarray, shape (R, S, 5)
        Each posture's sections in order, ``(b0, b1, b2, a1, a2)`` each.
    used : numpy.ndarray of bool, shape (R, S)
        Which sections to run (an identity section may be skipped).
    gain : float
        The output gain.
    fade : numpy.ndarray, shape (M,)
        The fade-in's factors of the first ``M`` samples.

    Returns
    -------
    numpy.ndarray, shape (R, N)
    """
    rows, n = flow.shape
    out = np.empty((rows, n))
    _chain(np.ascontiguousarray(flow, dtype=np.float64), np.ascontiguousarray(open_phase, dtype=np.bool_),
           np.ascontiguousarray(tilt[:, 0], dtype=np.float64), np.ascontiguousarray(tilt[:, 3], dtype=np.float64),
           np.ascontiguousarray(aspiration, dtype=np.float64), np.ascontiguousarray(voiced, dtype=np.bool_),
           np.ascontiguousarray(noise, dtype=np.float64), float(closed_factor),
           np.ascontiguousarray(sections, dtype=np.float64), np.ascontiguousarray(used, dtype=np.bool_),
           float(gain), np.ascontiguousarray(fade, dtype=np.float64), out)
    return out


@compiled
def _levinson(r: np.ndarray, order: int, a: np.ndarray, error: np.ndarray, reflection: np.ndarray) -> None:
    frames = r.shape[0]
    new = np.empty(order + 1)
    for f in range(frames):
        e = r[f, 0]
        silent = e == 0.0
        safe = 1.0 if silent else e
        a[f, 0] = 1.0
        for j in range(1, order + 1):
            a[f, j] = 0.0
        for m in range(1, order + 1):
            total = 0.0
            for j in range(1, m):
                total += a[f, j] * r[f, m - j]
            acc = r[f, m] + (total + 0.0)
            k = 0.0 if silent else -acc / safe
            reflection[m - 1, f] = k
            for j in range(1, m):  # every new coefficient from the old ones
                new[j] = a[f, j] + k * a[f, m - j]
            for j in range(1, m):
                a[f, j] = new[j]
            a[f, m] = k
            e = e * (1.0 - k * k)
            safe = 1.0 if silent else e
        error[f] = e


def levinson_frames(r: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Levinson–Durbin recursion of every frame (no checks: :func:`amd.speech.lpc.levinson` does them).

    Parameters
    ----------
    r : numpy.ndarray, shape (F, M)
        Autocorrelations, ``M > order``; a frame with ``r_0 = 0`` is silent.
    order : int
        Predictor order ``p >= 1``.

    Returns
    -------
    a : numpy.ndarray, shape (F, p + 1)
    error : numpy.ndarray, shape (F,)
    reflection : numpy.ndarray, shape (p, F)
        :math:`k_m` of every order (``inf`` or ``nan`` past a non-positive-definite order).
    """
    frames = r.shape[0]
    a = np.empty((frames, order + 1))
    error = np.empty(frames)
    reflection = np.empty((order, frames))
    _levinson(np.ascontiguousarray(r, dtype=np.float64), int(order), a, error, reflection)
    return a, error, reflection


@compiled
def _aberth(c: np.ndarray, max_iterations: int, tolerance: float, noise: float, roots_re: np.ndarray,
            roots_im: np.ndarray, found: np.ndarray) -> None:
    rows, p = c.shape
    x = np.empty(p)
    y = np.empty(p)
    settled = np.empty(p, dtype=np.bool_)
    for r in range(rows):
        found[r] = False
        radius = abs(c[r, p - 1]) ** (1.0 / p)
        if not (radius > 0.0 and radius < np.inf):
            continue
        for k in range(p):  # a circle of the roots' geometric mean modulus, turned off the real axis
            angle = 2.0 * np.pi * (k + 0.25) / p + 0.4
            x[k] = radius * np.cos(angle)
            y[k] = radius * np.sin(angle)
            settled[k] = False
        moving = True
        for _ in range(max_iterations):
            moving = False
            for i in range(p):
                if settled[i]:
                    continue
                xi, yi = x[i], y[i]
                pr, pi, dr, di = 1.0, 0.0, 0.0, 0.0  # Horner: P(z) and P'(z)
                modulus = math.sqrt(xi * xi + yi * yi)
                bound = 1.0  # and the same sum of the coefficients' moduli at |z|: P's rounding scale
                for k in range(p):
                    t = dr * xi - di * yi + pr
                    di = dr * yi + di * xi + pi
                    dr = t
                    t = pr * xi - pi * yi + c[r, k]
                    pi = pr * yi + pi * xi
                    pr = t
                    bound = bound * modulus + abs(c[r, k])
                at_rounding = math.sqrt(pr * pr + pi * pi) <= noise * bound
                d = dr * dr + di * di
                nr = (pr * dr + pi * di) / d  # Newton's step P / P'
                ni = (pi * dr - pr * di) / d
                sr, si = 0.0, 0.0  # the sum of 1 / (z_i - z_j) over the other estimates
                for j in range(p):
                    if j != i:
                        ur = xi - x[j]
                        ui = yi - y[j]
                        q = ur * ur + ui * ui
                        sr += ur / q
                        si -= ui / q
                er = 1.0 - (nr * sr - ni * si)  # Aberth's step N / (1 - N S)
                ei = -(nr * si + ni * sr)
                q = er * er + ei * ei
                wr = (nr * er + ni * ei) / q
                wi = (ni * er - nr * ei) / q
                x[i] = xi - wr
                y[i] = yi - wi
                if at_rounding:  # P(z) is as small as its rounding allows: z is a root to working precision
                    settled[i] = True
                elif (wr * wr + wi * wi <= tolerance * tolerance * (x[i] * x[i] + y[i] * y[i])
                      and nr * nr + ni * ni <= 1e-6 * (xi * xi + yi * yi)):  # a tiny step at a root, not
                    settled[i] = True                                       # beside another estimate
                else:
                    moving = True
            if not moving:
                break
        if moving:
            continue
        # Vieta: the roots' sum is -c_1 and the sum of their squares c_1^2 - 2 c_2 (p >= 2)
        s1r, s1i, s2r, s2i, size = 0.0, 0.0, 0.0, 0.0, 0.0
        for k in range(p):
            s1r += x[k]
            s1i += y[k]
            s2r += x[k] * x[k] - y[k] * y[k]
            s2i += 2.0 * x[k] * y[k]
            size += x[k] * x[k] + y[k] * y[k]
        want2 = c[r, 0] * c[r, 0] - (2.0 * c[r, 1] if p >= 2 else 0.0)
        bar = 1e-8 * (1.0 + size)
        if (abs(s1r + c[r, 0]) <= bar and abs(s1i) <= bar
                and abs(s2r - want2) <= bar and abs(s2i) <= bar):
            for k in range(p):
                roots_re[r, k] = x[k]
                roots_im[r, k] = y[k]
            found[r] = True


def aberth_roots(c: np.ndarray, max_iterations: int = 60,
                 tolerance: float = 1e-14) -> tuple[np.ndarray, np.ndarray]:
    """The roots of monic polynomials by the Aberth–Ehrlich iteration (no checks:
    :func:`amd.speech.lpc.polynomial_roots` does them).

    Parameters
    ----------
    c : numpy.ndarray, shape (F, p)
        ``c[f, k]`` is the coefficient of :math:`z^{p-1-k}` of :math:`z^p + c_0 z^{p-1} + … + c_{p-1}`.
    max_iterations : int
        Sweeps before a polynomial is given up.
    tolerance : float
        An estimate is settled once its last step is at most ``tolerance`` times its modulus (and its
        Newton step at most a thousandth of it).

    Returns
    -------
    roots : numpy.ndarray of complex, shape (F, p)
        The roots of each polynomial found (unordered); ``nan`` in a row not found.
    found : numpy.ndarray of bool, shape (F,)
        Whether every estimate of the row settled and the roots pass Vieta's two checks; a row not
        found (a zero constant term: a zero root; a multiple root; no convergence) is for the caller.
    """
    rows, p = c.shape
    re = np.full((rows, p), np.nan)
    im = np.full((rows, p), np.nan)
    found = np.empty(rows, dtype=np.bool_)
    noise = 4.0 * (p + 1) * float(np.finfo(np.float64).eps)  # Horner's rounding: a few ulps per step
    _aberth(np.ascontiguousarray(c, dtype=np.float64), int(max_iterations), float(tolerance), noise, re, im, found)
    return re + 1j * im, found


@compiled
def _linear_filter(b: np.ndarray, a: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    taps = b.shape[0]
    z = np.zeros(max(1, taps - 1))
    for k in range(x.shape[0]):
        xn = x[k]
        if taps > 1:
            yn = z[0] + b[0] * xn
            for m in range(taps - 2):
                z[m] = z[m + 1] + xn * b[m + 1] - yn * a[m + 1]
            z[taps - 2] = xn * b[taps - 1] - yn * a[taps - 1]
        else:
            yn = xn * b[0]
        out[k] = yn


def linear_filter(b: object, a: object, x: np.ndarray) -> np.ndarray:
    """``scipy.signal.lfilter(b, a, x)`` of a 1-D signal from rest, the same bits: direct form II
    transposed, ``b`` and ``a`` zero-padded to one length and divided by ``a[0]``,
    :math:`y_n = z_0 + b_0 x_n`, :math:`z_m \\leftarrow (z_{m+1} + x_n b_{m+1}) - y_n a_{m+1}`, the last
    :math:`z \\leftarrow x_n b_L - y_n a_L`, as SciPy's loop computes them. Compiled here so that a
    process that speaks or hears never loads ``scipy.signal`` (about 1 s of processor time, most of it
    SciPy's statistics). ``a`` must have at least two coefficients and ``a[0] != 0``."""
    b = np.asarray(b, dtype=np.float64).ravel()
    a = np.asarray(a, dtype=np.float64).ravel()
    if len(a) < 2 or a[0] == 0:
        raise ValueError(f"a must have at least two coefficients and a[0] != 0, got {a}")
    if len(a) != len(b):
        taps = max(len(a), len(b))
        b, a = np.concatenate([b, np.zeros(taps - len(b))]), np.concatenate([a, np.zeros(taps - len(a))])
    if a[0] != 1.0:  # (a division by 1 changes no bit)
        b, a = b / a[0], a / a[0]
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"x must be one signal (1-D), got shape {x.shape}")
    out = np.empty(len(x))
    _linear_filter(b, a, x, out)
    return out


@compiled
def _held_flow(starts: np.ndarray, first: np.ndarray, scale: np.ndarray, amplitude: np.ndarray, peak: float,
               flow: np.ndarray, open_phase: np.ndarray) -> None:
    rows, samples = flow.shape
    periods = starts.shape[1]
    for r in range(rows):
        amp = amplitude[r]
        p = 0
        for n in range(samples):
            while p + 1 < periods and first[r, p + 1] <= n:
                p += 1
            tau = (float(n) - starts[r, p]) / scale[r, p]
            if tau >= 0.0 and tau <= 1.0:
                flow[r, n] = amp * (peak * tau * tau * (1.0 - tau))
            else:
                flow[r, n] = amp * 0.0
            open_phase[r, n] = tau < 1.0 and amp > 0.0


def held_flow(starts: np.ndarray, first: np.ndarray, scale: np.ndarray, amplitude: np.ndarray,
              samples: int, peak: float) -> tuple[np.ndarray, np.ndarray]:
    """The KLGLOTT88 flow and open phase of held postures from their periods (no checks:
    :func:`amd.speech.steady.held_sources` computes the periods).

    Sample ``n`` of row ``r`` belongs to the last period ``p`` with ``first[r, p] <= n``; its normalised
    time is :math:`\\tau = (n - t_p) / s_p` (``starts``, ``scale``), its flow ``amplitude[r]`` times
    :func:`amd.speech.klatt.klglott88_flow`'s :math:`\\mathrm{peak}\\,\\tau\\,\\tau\\,(1 - \\tau)` on
    :math:`0 \\le \\tau \\le 1` (0 elsewhere), and it is in the open phase when :math:`\\tau < 1` and the
    amplitude is positive: the numbers of expanding the periods sample by sample with NumPy, without
    its seven temporary arrays of every sample.

    Parameters
    ----------
    starts, scale : numpy.ndarray, shape (R, P)
        Each period's start (fractional samples) and ``OQ`` times its length.
    first : numpy.ndarray of int64, shape (R, P)
        Each period's first sample (non-decreasing, ``first[:, 0] == 0``).
    amplitude : numpy.ndarray, shape (R,)
    samples : int
    peak : float
        The flow's scale, :data:`amd.speech.klatt.KLGLOTT88_SCALE` (27/4).

    Returns
    -------
    flow : numpy.ndarray, shape (R, samples)
    open_phase : numpy.ndarray of bool, shape (R, samples)
    """
    rows = len(amplitude)
    flow = np.empty((rows, samples))
    open_phase = np.empty((rows, samples), dtype=np.bool_)
    _held_flow(np.ascontiguousarray(starts, dtype=np.float64), np.ascontiguousarray(first, dtype=np.int64),
               np.ascontiguousarray(scale, dtype=np.float64), np.ascontiguousarray(amplitude, dtype=np.float64),
               float(peak), flow, open_phase)
    return flow, open_phase
