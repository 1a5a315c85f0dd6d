"""A gait a person walks: the human height (``gait.height = "human"``; ``"paper"`` is eqs. 1-13 literally).

The LIPM (eq. 1) keeps the COM at the constant height ``h``; the paper does not say where the
pelvis is, and the planner puts it as high as the legs allow (:mod:`~exowalk.planning.pelvis`:
the smooth minimum of the two legs' reach heights). With eq. 13's swing the *trailing* leg is
what sets that height in early single support: the swing ankle leaves the floor at rest, 20-28
cm behind the pelvis, and rises by millimetres while the pelvis moves on, so the pelvis dips and
the stance knee bends to 33 deg (a person: 15-20 deg at loading, 5 deg mid-stance), which costs
150-180 N m of knee torque. The human height changes five things and keeps the rest:

1. **The swing foot lifts in early swing** (``toe-off lift``): the swing ankle gets
   ``H b(s / T_sw)`` on top of eq. 13, ``b`` rising from lift-off (value and slope 0, curvature
   ``12 / u_1^2``: the foot leaves the floor with eq. 13's zero speed but accelerates upward at
   once) to 1 at ``u_1 = TOE_RISE`` of the swing, held, and back to 0 (a C2 quintic) between
   ``TOE_FALL``: the landing (eq. 13's end, the press of :mod:`~exowalk.planning.ankle`) is
   unchanged. ``H`` is chosen from the legs (:func:`swing_lift`): at ``u_1`` the swing knee is
   folded to ``SWING_KNEE_DEG`` with the pelvis at the stance leg's reach, so the swing leg no
   longer limits the pelvis and the swing knee flexes as a person's does in initial swing.
   The pelvis height is then still :func:`~exowalk.planning.pelvis.pelvis_height` of the actual
   ankles (every leg within reach by construction, C1, periodic), but in single support it is
   the stance leg's reach, ``z_p = z_a + sqrt(R^2 - r_h^2)``: an inverted-pendulum arc,
   highest over the stance foot, lowest in double support, where both feet are on the floor.

2. **The double support is timed from the legs** (:func:`double_support`). In double support
   the pelvis is at the reach ``R`` of the trailing leg (foot flat: it cannot rise on its toes),
   so the leading (loading) knee is flexed by the geometry alone. With both feet on the floor a
   step ``s = L_S / 2`` apart and the pelvis ``d_t`` ahead of the trailing ankle and ``s - d_t``
   behind the leading one (the lateral offsets are the same for both legs and cancel), the
   leading leg's hip-to-ankle distance is ``sqrt((s - d_t)^2 + R^2 - d_t^2)``; it is at least
   ``D = D(theta)`` (the leg at knee flexion ``theta``, :func:`leg_length`) while

       d_t <= d_max = (s + (R^2 - D^2) / s) / 2.                                  (H1)

   The trailing foot must therefore lift off before the pelvis is ``d_max`` ahead of it. The
   COM of the LIPM crosses the step symmetrically about mid-stance: relative to the new stance
   foot ``x = (s/2) sinh(omega tau) / sinh(omega T_S / 2)`` (``tau`` from mid-stance, eq. 1 with
   the ZMP at the foot, unsmoothed), so a double support of ``T_ds`` centred on the change of
   support lifts the trailing foot at ``d_t = s - (s/2) sinh(omega (T_S - T_ds) / 2) /
   sinh(omega T_S / 2)``, and (H1) holds for

       T_ds <= T_S - (2 / omega) asinh((2 (s - d_max) / s) sinh(omega T_S / 2)).     (H2)

   The double support (and with it the smoothing window of eqs. 10-11, which must lie inside
   it) is ``min(gait.T_t, T_ds)``, not shorter than ``MIN_DS_SHARE gait.T_t``; ``theta =
   LOADING_KNEE_DEG`` = 19 deg, one degree inside the 20 deg a person shows at loading for the
   smoothing and the pelvis offset the closed form leaves out (the smoothed COM is slower in
   double support than (H2)'s, so (H2) errs on the short side). The paper's default (``T_t =
   0.26`` s, ``L_S = 0.66`` m, ``h = 0.73`` m) gives 0.0958 s (the planner rounds it down to whole
   samples of the stretched walk: 0.095 s).

3. **The pelvis sways less**: the multibody ZMP correction lets the full model's ZMP stray
   ``LATERAL_BAND`` (20 mm) medially of eq. 9's (the paper height: 0), which keeps both hip rolls
   within +-8 deg (the swing leg, with its foot lifted, is abducted by the pelvis's sway).

4. **The landing's press outlasts the double support**: the press of
   :mod:`~exowalk.planning.ankle` (the reference going on below the floor after the touch-down at
   the landing speed, back on the floor at rest) lasts ``PRESS_SHARE gait.T_t`` (0.26 s, the
   paper's whole double support) instead of half the double support. The pelvis follows the
   pressing leg down and back up; over the paper's ``T_t / 2`` with the shortened double
   support the rebound came while the trailing foot was still on the floor and straightened
   its knee at 3.97 rad/s (the drive gives 3.27: the plan then landed at 0.15 m/s, and on the
   floor its touch-downs drifted early by 0.33 s in seven steps), while over ``T_t`` the press
   bottoms out after the trailing foot has left and the stance leg alone carries the rebound
   (the landing stays at 0.3 m/s). It runs into single support, so the repeated cycle starts
   where the initial step's press ends (``periodic_start`` later by ``k (press - T_ds / 2)``: the
   cycle's two halves then hold the repeated step's press only, mirror images of each other).

5. **The full model's ZMP stays under the ankle** (:data:`SAGITTAL_BAND` = 0, the multibody ZMP
   correction's forward dead band; ``gait.multibody_zmp_band_x`` set wins). The ground model's
   ankles are passive (pitch spring 39.5 N m/rad, :mod:`exowalk.model.ground`): a stance foot's
   centre of pressure lies at its ankle's projection to within ``k_a d_theta / F_z``, 0.7 mm per
   degree of spring deflection at 1 kN. The paper height's band (``foot_length / 2 - 40`` mm) lets
   the ZMP sweep the foot, -84 mm at loading to +85 mm before lift-off on the human plan: moments
   of up to 90 N m at the ankle that the plant cannot give, which the crutch spring's pitch moment
   and, through the pelvis, the stance hip pitch carried instead (measured, docs/interpretation.md,
   "The paper's experiment on the floor"). Eq. 9 puts the ZMP at the ankle in single support; the
   correction now keeps the full model's there, to its residual (-15 ... +22 mm). The lateral band
   (3.) stays: measured, without it the hip roll is at its limit on twice the ticks.

The initial step keeps eq. 13 (its swing foot starts beside the stance foot: nothing trails).

**What stays.** The footsteps, the DCM reference, eq. 9's ZMP and the COM of eq. 6 are the
paper's closed forms with the constant ``omega = sqrt(g / h)`` (the double support's length is
their only input that changes). The vertical motion of the point mass is not in eqs. 1-9: we
keep ``omega`` constant and read eq. 9's ZMP as the *virtual repellent point* of the 3D DCM
(Englsberger, Ott & Albu-Schaeffer 2015, "Three-dimensional bipedal walking control based on
divergent component of motion", IEEE T-RO 31(2):355-368): with ``xi = c + cdot / omega``,
``xi_dot = omega (xi - v)`` holds in 3D, the horizontal parts are eqs. 5-7 exactly, and the
VRP's height is ``v_z = z_c - (g + zdd_c) / omega^2``. The ZMP of a point mass at height
``z_c = h + dz(t)`` under that force is (:func:`point_mass_zmp`)

    p = c - (c - v) (1 + dz / h) / (1 + dzdd / g),                                    (H3)

i.e. the height's effect is a scale of ``c - v`` by ``(1 + dz/h)/(1 + dzdd/g)``: in the stretched
walk (the LIPM of ``omega / k``) 7 mm RMS, 23 mm at most in single support and 51 mm at the
landing's press (the paper height: 7, 39, 39 mm; ``plan.json`` ``height.zmp_shift_mm``). That
is left to the multibody ZMP correction (:mod:`~exowalk.planning.mbzmp`), which already makes the full model's ZMP (its
height, its legs, the stretch) follow eq. 9's: a time-varying ``omega`` would change the closed
forms of eqs. 8-11 and the DCM reference for a few millimetres the correction absorbs anyway.
"""

from __future__ import annotations

import math

import numpy as np

from exowalk.errors import ExowalkError

LOADING_KNEE_DEG = 19.0  # (H1)'s knee: a person's loading flexion (15-20 deg), 1 deg of margin
SWING_KNEE_DEG = 45.0  # the swing knee at the end of the lift's rise (a person: 60-67 deg at its peak)
TOE_RISE = 0.3  # the lift rises over this share of the swing ...
TOE_FALL = (0.45, 0.85)  # ... and falls back to eq. 13 between these shares (the landing untouched)
MIN_DS_SHARE = 0.3  # the double support is never shorter than this share of gait.T_t
PRESS_SHARE = 1.0  # the landing's press lasts max(T_ds / 2, PRESS_SHARE gait.T_t) (module docstring, 4.)
LATERAL_BAND = 0.02  # [m] the multibody ZMP correction's lateral dead band (planning/mbzmp.py)
SAGITTAL_BAND = 0.0  # [m] its forward / backward dead band: the passive ankle's CoP (module docstring, 5.)

Jet = tuple[np.ndarray, np.ndarray, np.ndarray]


def sagittal_band(band_x: float | None, human: bool) -> float | None:
    """The multibody ZMP correction's forward dead band: ``gait.multibody_zmp_band_x`` where set,
    else :data:`SAGITTAL_BAND` for the human height (5. of the module docstring) and None (the
    correction's own default, ``foot_length / 2 - 40`` mm) for the paper's."""
    if band_x is not None:
        return float(band_x)
    return SAGITTAL_BAND if human else None


def leg_length(knee: float, l1: float, l2: float) -> float:
    """Hip-to-ankle distance of a leg whose knee is flexed by ``knee`` [rad] (law of cosines)."""
    return math.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * math.cos(knee))


def liftoff_distance(s: float, R: float, D: float) -> float:
    """``d_max`` of (H1): the farthest the pelvis may be ahead of the trailing ankle, both feet
    on the floor ``s`` apart, with the trailing leg at ``R`` and the leading one at least ``D``."""
    return 0.5 * (s + (R * R - D * D) / s)


def liftoff_lag(w: float, T_S: float, s: float, T_ds: float) -> float:
    """``d_t``: the unsmoothed LIPM's COM ahead of the trailing ankle at the end of a double
    support of ``T_ds`` centred on the change of support (module docstring)."""
    return s - 0.5 * s * math.sinh(0.5 * w * (T_S - T_ds)) / math.sinh(0.5 * w * T_S)


def double_support(w: float, T_S: float, L_S: float, l1: float, l2: float, extension: float,
                   T_t: float, knee_deg: float | None = None) -> float:
    """The human height's double support [s, gait time] by (H2), within ``[MIN_DS_SHARE T_t, T_t]``.

    Parameters
    ----------
    w : float
        ``omega = sqrt(g / h)`` [1/s] (eq. 1).
    T_S, L_S : float
        The repeated step's duration [s] and swing travel [m] (the feet advance ``L_S / 2``).
    l1, l2 : float
        Thigh and shank [m].
    extension : float
        ``gait.max_leg_extension``: the trailing leg's reach is ``extension (l1 + l2)``.
    T_t : float
        ``gait.T_t``, the paper's double support and smoothing window [s]: the upper bound.
    knee_deg : float, optional
        ``theta`` of (H1), the leading knee's largest flexion when the trailing foot leaves
        (default :data:`LOADING_KNEE_DEG`).
    """
    knee_deg = LOADING_KNEE_DEG if knee_deg is None else knee_deg
    s = 0.5 * L_S
    R = extension * (l1 + l2)
    D = leg_length(math.radians(knee_deg), l1, l2)
    d_max = liftoff_distance(s, R, D)
    ratio = 2.0 * (s - d_max) / s
    if ratio <= 0.0:  # a short step: the legs reach whatever the timing
        return float(T_t)
    T_ds = T_S - (2.0 / w) * math.asinh(ratio * math.sinh(0.5 * w * T_S))
    return float(min(T_t, max(MIN_DS_SHARE * T_t, T_ds)))


def _quartic_rise(v: np.ndarray) -> Jet:
    """``6v^2 - 8v^3 + 3v^4`` on [0, 1] (1 after) and its two derivatives in ``v``: 0 and slope 0 at
    0 with curvature 12, 1 with slope and curvature 0 at 1."""
    v = np.clip(v, 0.0, 1.0)
    return v * v * (6.0 + v * (-8.0 + 3.0 * v)), 12.0 * v * (1.0 - v) ** 2, 12.0 * (1.0 - v) * (1.0 - 3.0 * v)


def _quintic_step(u: np.ndarray) -> Jet:
    u = np.clip(u, 0.0, 1.0)
    return (u**3 * (10.0 + u * (-15.0 + 6.0 * u)), 30.0 * u**2 * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


def toe_off_lift(u: np.ndarray) -> Jet:
    """The lift's shape ``b`` over the swing share ``u`` and its two derivatives in ``u``.

    ``b = r(u / u_1) (1 - f((u - u_2) / (u_3 - u_2)))`` with the quartic rise ``r`` (value and
    slope 0 at lift-off, curvature ``12 / u_1^2``: the foot accelerates upward from rest at once)
    over ``u_1 = TOE_RISE`` and the quintic smoothstep ``f`` over ``TOE_FALL = (u_2, u_3)``;
    ``b = 0`` with both derivatives from ``u_3`` on (C2 into eq. 13's landing).
    """
    u = np.asarray(u, dtype=np.float64)
    u1 = TOE_RISE
    u2, u3 = TOE_FALL
    R, Rd, Rdd = _quartic_rise(u / u1)
    inside = u < u1
    Rd = np.where(inside, Rd / u1, 0.0)
    Rdd = np.where(inside, Rdd / (u1 * u1), 0.0)
    F, Fd, Fdd = _quintic_step((u - u2) / (u3 - u2))
    Fd, Fdd = Fd / (u3 - u2), Fdd / (u3 - u2) ** 2
    return R * (1.0 - F), Rd * (1.0 - F) - R * Fd, Rdd * (1.0 - F) - 2.0 * Rd * Fd - R * Fdd


def swing_lift(hip_sw: np.ndarray, ankle_sw: np.ndarray, hip_st: np.ndarray, ankle_st: np.ndarray,
               l1: float, l2: float, extension: float, knee_deg: float | None = None) -> float:
    """The lift ``H`` [m] that folds the swing knee to ``knee_deg`` at the end of the rise.

    The pelvis is taken at the stance leg's reach, ``z_p = z_a + sqrt(R^2 - r_st^2)`` (``r_st``
    the stance hip's horizontal distance from its ankle); the swing ankle, at horizontal distance
    ``r_sw`` from its hip, must then be ``sqrt(D^2 - r_sw^2)`` below it, ``D = leg_length(knee)``:
    ``H = z_p - sqrt(D^2 - r_sw^2) - z_sw`` (``z_sw`` the eq. 13 height without the lift), not
    below 0. Points are (3,) arrays, ``z`` of the hips ignored; ``knee_deg`` defaults to
    :data:`SWING_KNEE_DEG`."""
    knee_deg = SWING_KNEE_DEG if knee_deg is None else knee_deg
    R = extension * (l1 + l2)
    D = leg_length(math.radians(knee_deg), l1, l2)
    r_st2 = float((hip_st[0] - ankle_st[0]) ** 2 + (hip_st[1] - ankle_st[1]) ** 2)
    r_sw2 = float((hip_sw[0] - ankle_sw[0]) ** 2 + (hip_sw[1] - ankle_sw[1]) ** 2)
    if not r_st2 < R * R:
        raise ExowalkError("gait.step.L_S", "the stance leg cannot reach its foot at the end of the swing's lift")
    z_p = float(ankle_st[2]) + math.sqrt(R * R - r_st2)
    return max(0.0, z_p - math.sqrt(max(D * D - r_sw2, 0.0)) - float(ankle_sw[2]))


def point_mass_zmp(c: np.ndarray, v: np.ndarray, dz: np.ndarray, dzdd: np.ndarray, h: float,
                   g: float) -> np.ndarray:
    """(H3): the ZMP (n, 2) of a point mass at height ``h + dz`` whose horizontal motion is eq. 5-7's
    with the virtual repellent point ``v`` (eq. 9's ZMP), ``c`` its COM (n, 2), ``dzdd`` the
    height's acceleration (same time as ``omega = sqrt(g / h)``): ``c - (c - v) (1 + dz/h) /
    (1 + dzdd/g)`` (Englsberger et al. 2015, module docstring)."""
    scale = (1.0 + np.asarray(dz) / h) / (1.0 + np.asarray(dzdd) / g)
    return c - (c - v) * scale[:, None]
