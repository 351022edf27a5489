"""In-tire accelerometer friction (Hong, Erdogan, Hedrick, Borrelli): one revolution of radial and
lateral samples in, F_y, M_z and friction out, over the last ``n_fit`` revolutions.

Per revolution (``intire_revolution``): the contact patch from the two peaks of the radial jerk
(Sec. 2.1: the leading edge is the largest rise, the trailing edge the largest fall after it); the
lateral acceleration only inside the patch (Sec. 2.2); Table 2's classification; the shift removal
of (8) by subtracting the value at the patch centre (category 1); double integration with zero
boundary conditions at the leading edge; the least-squares fit of (14) over the stored profiles of the
last revolutions, each replaced by its fit (15); F_y = -2 alpha c (16).

M_z, two modes (``mode``):
- MODE_PAPER: the pneumatic trail t = eta a of (17)-(18): M_z carries no information of its own, so
  the brush solve returns |F_y| / F_z times a factor of eta alone (2.9 at eta = 0.25).
- MODE_PROFILE: from the measured curvature distribution. The tread force per length is taken as the
  carcass curvature y'' times -c / (2a) (the parabola's mean curvature 2 alpha times -c is F_y in (16)):
  F_y = -c y'_T / (2a) and M_z = -c (y_T - a y'_T) / (2a), the integral and first moment of y'' over the
  patch by parts, from the double integral's end values (y_T, y'_T = velocity / vbar) averaged over the
  same revolutions. The random shift of Fig. 9 is removed as the revolution's mean lateral acceleration
  (the earlier Algorithm 1's de-trending): over a whole turn the true lateral acceleration averages to
  zero, and the orientation error outside the patch nearly so.

Friction from the brush model with parabolic pressure (kernels/brush.py symbols, x = |theta sigma|):
the trail ratio t / a = (1 - x)^3 / (3 (1 - x + x^2 / 3)) fixes x, then
mu = |F_y| / (3 F_z x (1 - x + x^2 / 3)).
A trail ratio at or above 1/3 is the linear range, too little slip for friction: NOT_OBSERVABLE (the
paper's straight driving on the toe angle), and so, in the profile mode, is x below ``x_min`` (mu =
u / (3 x ...) grows without bound as x -> 0, and a trail biased high reads as high grip); at or below 0,
full sliding: mu = |F_y| / F_z.
``intire_assemble`` collects a revolution from the modules' 14-sample blocks (dbc/mufric_tire.dbc):
a missing, repeated or reordered block, a failed CRC or counter, or a non-finite sample discards the
revolution it falls in.

Also NOT_OBSERVABLE: |F_y| / F_z below ``u_min``, fewer than 3 revolutions stored, or a force measure
whose mean over the stored revolutions is within SNR_MIN standard errors of zero (a random shift per
revolution, Fig. 9, can otherwise pass for a lateral force on the toe angle alone).
"""

import math

from ..jit import njit

MODE_PAPER, MODE_PROFILE = 0, 1
IT_OK, IT_NOT_OBSERVABLE, IT_BAD_PATCH, IT_BAD_INPUT = 0, 1, 2, 3
# out[] columns
(IO_MU, IO_FY, IO_MZ, IO_TRAIL, IO_A, IO_STATUS, IO_CATEGORY, IO_N_PATCH, IO_X) = range(9)
N_IO = 9
MAXP = 1024  # most samples a stored patch profile keeps (at 14 kHz a 0.15 m patch below 7.4 km/h is longer)
# ring[] columns: count of stored revolutions, next slot
R_COUNT, R_NEXT = 0, 1
N_MOM = 4  # buf_mom columns: y'_T, y_T, a, this revolution's alpha
SNR_MIN = 3.0  # the force measure's mean must exceed this many of its standard errors


@njit
def trail_ratio_invert(tr):
    """x = |theta sigma| in [0, 1] with (1 - x)^3 / (3 (1 - x + x^2 / 3)) = tr (monotone: bisection)."""
    if not (tr < 1.0 / 3.0):
        return 0.0
    if tr <= 0.0:
        return 1.0
    lo = 0.0
    hi = 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        f = (1.0 - mid) ** 3 / (3.0 * (1.0 - mid + mid * mid / 3.0))
        if f > tr:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit
def intire_revolution(a_r, a_y, n, fs, fz, r0, c_bend, eta, mode, n_fit, u_min, x_min, buf_y, buf_g, buf_mom, buf_len,
                      ring, out):
    """Process one revolution of ``n`` samples (a_r, a_y at ``fs``) and fit over the last ``n_fit``.

    Buffers (preallocated): buf_y / buf_g (n_fit, MAXP) the stored (fitted) deflection profiles and their
    regressors for alpha, buf_len (n_fit,) their lengths; buf_mom (n_fit, N_MOM) per revolution y'_T, y_T, a
    for the profile mode and the revolution's own alpha; ring[R_COUNT], ring[R_NEXT]. Writes out[IO_*]; returns the
    status.
    """
    for c in range(N_IO):
        out[c] = math.nan
    out[IO_STATUS] = IT_BAD_INPUT
    if n < 16 or n > a_r.shape[0] or n > a_y.shape[0] or not (fs > 0.0) or not (fz > 0.0) or not (r0 > 0.0) \
            or not (c_bend > 0.0):
        return IT_BAD_INPUT
    # buffers of the wrong shape would be written out of bounds (numba does not check): refuse them
    if (n_fit < 1 or buf_y.shape[0] < n_fit or buf_g.shape[0] < n_fit or buf_mom.shape[0] < n_fit
            or buf_len.shape[0] < n_fit or buf_y.shape[1] < MAXP or buf_g.shape[1] < MAXP or buf_mom.shape[1] < N_MOM
            or ring.shape[0] < 2 or out.shape[0] < N_IO or not (0.0 <= ring[R_NEXT] < n_fit)):
        return IT_BAD_INPUT
    for i in range(n):
        if not (math.isfinite(a_r[i]) and math.isfinite(a_y[i])):
            return IT_BAD_INPUT
    # 2.1 contact patch: the largest rise of the radial acceleration, then the largest fall after it; the
    # jerk is a difference over 2 H samples (a single-sample difference drowns in noise at low speed)
    H = 3
    iL = -1
    jmax = 0.0
    s = 0.0
    for i in range(H, n - H):
        j = a_r[i + H] - a_r[i - H]
        s += abs(j)
        if j > jmax:
            jmax = j
            iL = i
    iT = -1
    jmin = 0.0
    for i in range(iL + 1, n - H):
        j = a_r[i + H] - a_r[i - H]
        if j < jmin:
            jmin = j
            iT = i
    # a patch is a clear rise and fall within a quarter of the revolution, with samples enough to fit
    mean_jerk = s / (n - 2 * H)
    m = iT - iL
    out[IO_STATUS] = IT_BAD_PATCH
    if iL < 0 or iT < 0 or m < 8 or m + 1 > MAXP or m > n // 4 or jmax < 5.0 * mean_jerk or -jmin < 5.0 * mean_jerk:
        return IT_BAD_PATCH
    phi = math.pi * m / n  # half the patch angle
    a = r0 * math.sin(phi)
    dt = 1.0 / fs
    vbar = 2.0 * a / (m * dt)  # (11): the mean speed over the patch
    out[IO_A] = a
    out[IO_N_PATCH] = m
    ic = iL + m // 2
    # Table 2: acceleration at the leading edge (1), the middle of the leading half (2) and the centre (3),
    # on the profile turned so that its deflection is negative
    sgn = 1.0
    vel = 0.0
    y = 0.0
    for i in range(iL, iT):
        vel += 0.5 * (a_y[i] + a_y[i + 1]) * dt
        y += vel * dt
    if y > 0.0:
        sgn = -1.0
    i2 = (iL + ic) // 2
    acc1 = sgn * a_y[iL]
    acc2 = sgn * a_y[i2]
    acc3 = sgn * a_y[ic]
    mean23 = 0.0
    for i in range(i2, ic + 1):
        mean23 += sgn * a_y[i]
    mean23 /= ic - i2 + 1
    cat1 = acc1 > acc2 > acc3 and mean23 > 0.0
    out[IO_CATEGORY] = 1.0 if cat1 else 2.0
    # (8)-(13): double integration from the leading edge with zero boundary conditions; x - x_L = -s
    sub = a_y[ic]  # (8): the centre value holds the shift B (and 2 alpha v_c^2)
    gfac = math.sin(phi) ** 2 if cat1 else 1.0  # (12): alpha (1 - v_c^2 / vbar^2) = alpha sin^2(phi); (13): 1
    mean_y = 0.0  # the revolution's mean: the shift B (the lateral acceleration itself has zero mean over a turn)
    for i in range(n):
        mean_y += a_y[i]
    mean_y /= n
    k = int(ring[R_NEXT])
    vel = 0.0
    y = 0.0
    vel1 = 0.0
    y1 = 0.0
    buf_y[k, 0] = 0.0
    buf_g[k, 0] = 0.0
    for j in range(m):
        i = iL + j
        ay0 = a_y[i] - (sub if cat1 else 0.0)
        ay1 = a_y[i + 1] - (sub if cat1 else 0.0)
        vel_new = vel + 0.5 * (ay0 + ay1) * dt
        y += 0.5 * (vel + vel_new) * dt
        vel = vel_new
        # the same revolution without the centre subtraction for the profile mode
        vel1_new = vel1 + 0.5 * (a_y[i] + a_y[i + 1] - 2.0 * mean_y) * dt
        y1 += 0.5 * (vel1 + vel1_new) * dt
        vel1 = vel1_new
        sx = (j + 1) * vbar * dt  # distance from the leading edge
        buf_y[k, j + 1] = y
        buf_g[k, j + 1] = gfac * sx * sx
    buf_len[k] = m + 1
    # profile mode, per revolution: the curvature's integral y'_T and first moment y_T - a y'_T over the
    # patch (by parts, with zero boundary values at the leading edge), the revolution's mean (the shift B)
    # removed first; the compressive component is even about the centre with zero slope at the edges,
    # so it adds to neither
    buf_mom[k, 0] = vel1 / vbar
    buf_mom[k, 1] = y1
    buf_mom[k, 2] = a
    # this revolution's own alpha (before (15) replaces its profile), for the spread test below
    num_k = 0.0
    den_k = 0.0
    for j in range(m + 1):
        num_k += buf_y[k, j] * buf_g[k, j]
        den_k += buf_g[k, j] * buf_g[k, j]
    buf_mom[k, 3] = num_k / den_k if den_k > 0.0 else 0.0
    # (14): least squares over the stored profiles of the last n_fit revolutions (this one included)
    cnt = min(int(ring[R_COUNT]) + 1, n_fit)
    num = 0.0
    den = 0.0
    yp = 0.0
    mom = 0.0
    for r in range(cnt):
        kk = (k - r) % n_fit
        for j in range(int(buf_len[kk])):
            num += buf_y[kk, j] * buf_g[kk, j]
            den += buf_g[kk, j] * buf_g[kk, j]
        yp += buf_mom[kk, 0]
        mom += buf_mom[kk, 1] - buf_mom[kk, 2] * buf_mom[kk, 0]
    ring[R_COUNT] = cnt
    ring[R_NEXT] = (k + 1) % n_fit
    if not den > 0.0:
        return IT_BAD_PATCH
    alpha = num / den
    yp /= cnt
    mom /= cnt
    # the force measure per revolution (paper: alpha_k; profile: y'_T / 2a) must stand out of its own
    # revolution-to-revolution spread (the random shift, noise): mean beyond SNR_MIN standard errors
    f_sum = 0.0
    f_sq = 0.0
    for r in range(cnt):
        kk = (k - r) % n_fit
        f = buf_mom[kk, 3] if mode == MODE_PAPER else buf_mom[kk, 0] / (2.0 * buf_mom[kk, 2])
        f_sum += f
        f_sq += f * f
    f_mean = f_sum / cnt
    f_var = max(f_sq / cnt - f_mean * f_mean, 0.0) * cnt / max(cnt - 1, 1)
    distinct = cnt >= 3 and abs(f_mean) > SNR_MIN * math.sqrt(f_var / cnt)
    # (15): the stored profile becomes its fit
    for j in range(int(buf_len[k])):
        buf_y[k, j] = alpha * buf_g[k, j]
    # the deflection is y = alpha (x - x_L)^2 with y toward the force: F_y = -2 alpha c (16) in the
    # paper's axes, where a deflection to the negative side means a positive force
    if mode == MODE_PAPER:
        fy = -2.0 * alpha * c_bend  # (16)
        mz = -eta * a * fy  # (17)-(18)
    else:
        fy = -c_bend * yp / (2.0 * a)  # the mean curvature over the patch, as in (16)
        mz = -c_bend * mom / (2.0 * a)
    out[IO_FY] = fy
    out[IO_MZ] = mz
    u = abs(fy) / fz
    if not (u >= u_min) or not math.isfinite(u) or not distinct:
        out[IO_STATUS] = IT_NOT_OBSERVABLE
        return IT_NOT_OBSERVABLE
    tr = -mz / (fy * a)
    out[IO_TRAIL] = tr
    x = trail_ratio_invert(tr)
    out[IO_X] = x
    if x <= 0.0 or (mode == MODE_PROFILE and not x >= x_min):  # mu = u / (3x ...) ill-conditioned near x = 0
        out[IO_STATUS] = IT_NOT_OBSERVABLE
        return IT_NOT_OBSERVABLE
    out[IO_MU] = u / (3.0 * x * (1.0 - x + x * x / 3.0))
    out[IO_STATUS] = IT_OK
    return IT_OK


# revolution assembly from the modules' blocks (dbc/mufric_tire.dbc): state columns
(AS_LEN, AS_LAST_SEQ, AS_GOOD, AS_STARTED, AS_OUT_LEN) = range(5)
N_AS = 5
AS_NONE, AS_READY, AS_DISCARDED = 0, 1, 2


@njit
def intire_assemble(seq, rev_start, ok, samples_r, samples_y, n_s, st, cur_r, cur_y, rev_r, rev_y):
    """Append one block of ``n_s`` samples (sequence number ``seq`` mod 2^16, ``rev_start`` when it begins a
    revolution, ``ok`` False when its CRC or counter failed) to the revolution being collected in
    cur_r/cur_y. A block that starts a revolution closes the previous one: complete and in order, it is
    copied to rev_r/rev_y, its length put in st[AS_OUT_LEN] and AS_READY returned; a gap, a step back, a
    failed block or an overlong revolution discards it (AS_DISCARDED), never patched. Otherwise AS_NONE.
    st: float64[N_AS], zeros at start; rev_r/rev_y at least as long as cur_r.
    """
    status = AS_NONE
    cap = cur_r.shape[0]
    if n_s < 0 or n_s > samples_r.shape[0] or n_s > samples_y.shape[0] or rev_r.shape[0] < cap \
            or rev_y.shape[0] < cap or cur_y.shape[0] < cap:
        st[AS_GOOD] = 0.0
        return AS_NONE
    n_cur = int(st[AS_LEN])
    started = st[AS_STARTED] != 0.0
    in_order = not started or seq == (int(st[AS_LAST_SEQ]) + 1) % 65536
    st[AS_LAST_SEQ] = seq
    if rev_start:
        if started:
            if st[AS_GOOD] != 0.0 and in_order and n_cur > 0:
                for i in range(n_cur):
                    rev_r[i] = cur_r[i]
                    rev_y[i] = cur_y[i]
                st[AS_OUT_LEN] = n_cur
                status = AS_READY
            else:
                status = AS_DISCARDED
        st[AS_STARTED] = 1.0
        st[AS_GOOD] = 1.0
        n_cur = 0
    elif not started:
        return AS_NONE  # before the first revolution start: nothing to attach the block to
    elif not in_order:
        st[AS_GOOD] = 0.0
    if not ok or n_cur + n_s > cap:
        st[AS_GOOD] = 0.0
    else:
        for i in range(n_s):
            cur_r[n_cur + i] = samples_r[i]
            cur_y[n_cur + i] = samples_y[i]
            if not (math.isfinite(samples_r[i]) and math.isfinite(samples_y[i])):
                st[AS_GOOD] = 0.0
        n_cur += n_s
    st[AS_LEN] = n_cur
    return status
