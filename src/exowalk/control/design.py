"""The model design of the ARC (``control.arc.design = "model"``): every gain from a rule.

Pure numerics on what the controller's model gives (``exowalk.model.nominal``): the range of
M_d,ii(q) along the plan, the drive's torque limit and encoder resolution, the inverse-dynamics
torque along one planned cycle, the controller period and the gait period. docs/tuning.md
derives each rule and its stability condition; in short, per joint i (M = max M_d,ii over the
plan, b the drive's viscous friction, tau_max its limit, dt the controller period):

1. **Feedback** tau1 = -alpha^-1 kappa z, z = Lambda e + de (19, 48). On M e'' = tau it is
   ``M e'' + K e' + K Lambda e = 0`` with K = alpha^-1 kappa: a second-order loop of natural
   frequency omega_n and damping zeta for ``K = 2 zeta omega_n M``, ``Lambda = omega_n / (2 zeta)``.
   omega_n = min(2 pi bandwidth_hz, omega_torque, omega_noise), where the torque rule keeps the
   stiffness torque at the error budget e_b within a share of the limit,
   ``omega_n^2 M e_b <= feedback_share tau_max``, and the noise rule keeps the damping torque of
   the velocity noise sigma_v within a share, ``2 zeta omega_n M sigma_v <= noise_share tau_max``.
   kappa = K alpha (the paper's alpha is kept).
2. **Repetitive learning** (49) with a zero-phase Q filter and a lead (beyond the paper):
   ``phi_hat_{j+1}(p) = sat(Q * [phi_hat_j + Gamma alpha s z_j(. + lead) + c Q2_hat_j / s](p))``.
   With s -> 1 the repeating error's low-frequency part shrinks by (1 - gamma) per cycle for
   ``Gamma alpha = gamma K``; gamma = 1 - learn_reduction^(1 / learn_cycles) (0.684: 1 % in 4
   cycles). The filter's cut-off passes ``learn_energy`` (99.9 %) of the energy of the repeating
   error the feedback alone would leave (the nominal tau_ID along the cycle through the loop
   z / tau), and is never below the loop's own f_n (a narrower filter costs taps and buys
   nothing the feedback does not already give); the lead cancels the loop's phase at the
   cut-off, ``lead = -arg G(j w_c) / w_c``.
   Convergence (the robustness condition of iterative learning control) is checked over
   frequency for a true inertia J in {M / r, M, r M}: ``max_w |Q(jw)| |1 - gamma G_J(jw) e^{jw lead}|
   < 1`` with ``G_J = K (s + Lambda) e^{-s dt} / (J s^2 + (K + b) s + K Lambda)``; where it fails
   by the margin 0.02 the cut-off is narrowed (x0.85 at a time, the lead re-derived), then gamma
   lowered, until it holds.
   |phi_hat| <= phi_share tau_max (the bound of eq. 31).
3. **Observer** (51)-(55) with the model's M_d(q): Q2_tilde decays at K_d / M_d. Substituted
   into the loop it adds an integral of the error; Routh on ``J s^3 + (K + b) s^2 + K Lambda s +
   w_o K Lambda`` needs ``w_o < (K + b) / J``, i.e. ``w_o < 2 zeta omega_n`` for J = M. The rule
   w_o = observer_ratio omega_n (0.5: stable for J < 2.8 M) and K_d = w_o min M_d (so K_d / M_d(q)
   never exceeds w_o).
4. **RBF network** (26), (50) on normalised inputs (each of the 18 inputs mapped to [-1, 1] over
   the plan), centres on the plan, Gaussian width rbf_width x the mean spacing of neighbouring
   centres; initial weights the least-squares fit of the nominal H = -tau_ID along the plan;
   adaptation gain from a bandwidth rule, ``Phi_i alpha_i max|w|^2 = rbf_rate_ratio w_o K_i``, and
   a leak back to the initial weights at 1 / (10 T).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from exowalk.errors import ExowalkError

FREQ_POINTS = 4000  # frequency grid of the robustness check
LEARN_MARGIN = 0.02  # the derived design keeps max |Q (1 - gamma G e^{jw lead})| <= 1 - this


@dataclass(frozen=True, eq=False)
class ModelDesign:
    """The derived design, per joint (arrays of n) unless noted."""

    m_min: np.ndarray  # min / max of M_d,ii over the plan [kg m^2]
    m_max: np.ndarray
    omega_n: np.ndarray  # closed-loop natural frequency [rad/s]
    omega_torque: np.ndarray  # bound of the torque rule [rad/s]
    omega_noise: np.ndarray  # bound of the noise rule [rad/s]
    zeta: float
    K: np.ndarray  # alpha^-1 kappa [N m s/rad]
    Lambda: np.ndarray  # [1/s]
    kappa: np.ndarray
    alpha: np.ndarray
    gamma: float  # learning ratio per cycle
    Gamma: np.ndarray
    phi_bound: np.ndarray  # [N m]
    q_cutoff_hz: np.ndarray
    lead_s: np.ndarray
    learn_margin: np.ndarray  # 1 - max_w |Q (1 - gamma G e^{jw lead})| over the inertia family
    omega_o: np.ndarray  # observer bandwidth [rad/s]
    K_d: np.ndarray  # [kg m^2 / s]
    routh_margin: np.ndarray  # (K + b) / (J w_o) at J = M_max: > 1 is stable
    torque_at_budget: np.ndarray  # stiffness torque at the error budget [N m]
    noise_torque: np.ndarray  # damping torque of the velocity noise [N m]
    velocity_noise: float  # [rad/s]
    torque_limit: np.ndarray
    settle_s: np.ndarray  # 4 / (slowest decay rate) of the loop with the observer at J = M_max [s]

    def table(self) -> dict[str, list[float]]:
        """Every per-joint field as a list, scalars repeated (for printing / TOML)."""
        out = {}
        for k, v in asdict(self).items():
            a = np.asarray(v, dtype=np.float64)
            out[k] = (np.full(self.K.size, float(a)) if a.ndim == 0 else a).tolist()
        return out


def gaussian_sigma(cutoff_hz: float) -> float:
    """Std [s] of the Gaussian zero-phase filter with |Q| = 1/sqrt(2) at ``cutoff_hz``."""
    return math.sqrt(math.log(2.0)) / (2.0 * math.pi * cutoff_hz)


def q_gain(omega: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """|Q(j omega)| of that filter (real and positive: zero phase)."""
    s = gaussian_sigma(cutoff_hz)
    return np.exp(-0.5 * (np.asarray(omega) * s) ** 2)


def loop_gain(omega: np.ndarray, J: float, K: float, Lam: float, b: float, dt: float) -> np.ndarray:
    """``G(jw) = K z / (-u)``: the feedback loop from a feedforward torque u to K z, one tick late."""
    s = 1j * np.asarray(omega)
    return K * (s + Lam) / (J * s * s + (K + b) * s + K * Lam) * np.exp(-s * dt)


def learning_check(omega, cutoff_hz, lead, gamma, J, K, Lam, b, dt) -> float:
    """max over omega of |Q (1 - gamma G_J e^{j omega lead})| (< 1: the learning converges)."""
    g = loop_gain(omega, J, K, Lam, b, dt)
    return float(np.max(q_gain(omega, cutoff_hz) * np.abs(1.0 - gamma * g * np.exp(1j * omega * lead))))


def _cutoff_by_energy(tau_cycle: np.ndarray, dt: float, M: float, K: float, Lam: float, b: float,
                      share: float) -> float:
    """Smallest frequency below which ``share`` of the repeating z's energy lies."""
    N = tau_cycle.shape[0]
    f = np.fft.rfftfreq(N, dt)
    s = 1j * 2.0 * np.pi * f
    E = np.abs(np.fft.rfft(tau_cycle - tau_cycle.mean()) * (s + Lam) / (M * s * s + (K + b) * s + K * Lam)) ** 2
    E[0] = 0.0
    tot = E.sum()
    if not tot > 0.0:
        return float(f[1]) if f.size > 1 else 1.0
    c = np.cumsum(E) / tot
    return float(max(f[min(int(np.searchsorted(c, share)), f.size - 1)], f[1]))


def derive(rules, *, m_min: np.ndarray, m_max: np.ndarray, torque_limit: np.ndarray, viscous: np.ndarray,
           q_resolution: float, dt: float, period: float, tau_cycle: np.ndarray, alpha: np.ndarray) -> ModelDesign:
    """The model design for the rules ``rules`` (``config.control.ModelDesignConfig``).

    ``tau_cycle`` (N, n): the nominal inverse-dynamics torque over one planned cycle at ``dt``.
    Raises ``ExowalkError`` for a non-positive inertia or torque limit (naming the field)."""
    m_min, m_max = np.asarray(m_min, float), np.asarray(m_max, float)
    lim, b, alpha = np.asarray(torque_limit, float), np.asarray(viscous, float), np.asarray(alpha, float)
    n = m_max.size
    if not (np.isfinite(m_min).all() and (m_min > 0).all() and (m_max >= m_min).all()):
        raise ExowalkError("control.nominal", f"the model's inertia M_d must be positive, got {m_min.tolist()} kg m^2")
    if not (np.isfinite(lim).all() and (lim > 0).all()):
        raise ExowalkError("plant.drive.torque_limit", f"must be positive, got {lim.tolist()} N m")
    if not (dt > 0 and period >= 2 * dt):
        raise ExowalkError("period", f"must be at least two controller periods, got {period} s")
    zeta = float(rules.damping_ratio)
    sigma_v = float(rules.velocity_noise) if rules.velocity_noise is not None else q_resolution / (dt * math.sqrt(6.0))
    e_b = math.radians(rules.error_budget_deg)
    w_torque = np.sqrt(rules.feedback_share * lim / (m_max * e_b))
    w_noise = rules.noise_share * lim / (2.0 * zeta * m_max * max(sigma_v, 1e-12))
    w_n = np.minimum(np.minimum(2.0 * math.pi * rules.bandwidth_hz, w_torque), w_noise)
    K = 2.0 * zeta * w_n * m_max
    Lam = w_n / (2.0 * zeta)
    if rules.K is not None:
        K = np.asarray(rules.K, float)
    if rules.Lambda is not None:
        Lam = np.asarray(rules.Lambda, float)
    gamma = 1.0 - rules.learn_reduction ** (1.0 / rules.learn_cycles)
    Gamma = gamma * K / alpha if rules.Gamma is None else np.asarray(rules.Gamma, float).copy()
    phi_bound = rules.phi_share * lim if rules.phi_bound is None else np.asarray(rules.phi_bound, float)
    omega = np.logspace(-3.0, math.log10(math.pi / dt), FREQ_POINTS)  # resolves the narrowest Q filter
    cut, lead, margin = np.zeros(n), np.zeros(n), np.zeros(n)
    r = rules.robust_inertia_ratio
    for i in range(n):
        f_n = math.sqrt(K[i] * Lam[i] / m_max[i]) / (2.0 * math.pi)
        cut[i] = (max(_cutoff_by_energy(tau_cycle[:, i], dt, m_max[i], K[i], Lam[i], b[i], rules.learn_energy), f_n)
                  if rules.q_cutoff_hz is None else rules.q_cutoff_hz[i])

        def lead_at(c, i=i):  # the lead that cancels the loop's phase at the cut-off c [Hz]
            wc = 2.0 * math.pi * c
            return -float(np.angle(loop_gain(np.array([wc]), m_max[i], K[i], Lam[i], b[i], dt))[0]) / wc

        lead[i] = lead_at(cut[i]) if rules.lead_s is None else rules.lead_s[i]
        g_i = float(Gamma[i] * alpha[i] / K[i])  # the per-cycle ratio this joint really has

        def worst_of(c, ld, g, i=i):
            return max(learning_check(omega, c, ld, g, J, K[i], Lam[i], b[i], dt)
                       for J in (m_min[i] / r, m_max[i], m_max[i] * r))

        worst = worst_of(cut[i], lead[i], g_i)
        derived = rules.q_cutoff_hz is None and rules.lead_s is None and rules.Gamma is None
        tries = 0
        while derived and worst > 1.0 - LEARN_MARGIN and tries < 40:  # narrow Q (then lower gamma) until it holds
            tries += 1
            if tries <= 20:
                cut[i] *= 0.85
                lead[i] = lead_at(cut[i])
            else:
                g_i *= 0.8
                Gamma[i] = g_i * K[i] / alpha[i]
            worst = worst_of(cut[i], lead[i], g_i)
        margin[i] = 1.0 - worst
    w_o = rules.observer_ratio * w_n
    K_d = w_o * m_min if rules.K_d is None else np.asarray(rules.K_d, float)
    w_o = K_d / m_min
    routh = (K + b) / (m_max * w_o)
    settle = np.array([settling_time(m_max[i], K[i], Lam[i], b[i], w_o[i]) for i in range(n)])
    return ModelDesign(
        m_min=m_min, m_max=m_max, omega_n=np.sqrt(K * Lam / m_max), omega_torque=w_torque,
        omega_noise=w_noise, zeta=zeta, K=K, Lambda=Lam, kappa=K * alpha, alpha=alpha, gamma=gamma,
        Gamma=Gamma, phi_bound=phi_bound, q_cutoff_hz=cut, lead_s=lead, learn_margin=margin, omega_o=w_o,
        K_d=K_d, routh_margin=routh, torque_at_budget=K * Lam * e_b, noise_torque=K * sigma_v,
        velocity_noise=sigma_v, torque_limit=lim, settle_s=settle,
    )


def settling_time(J: float, K: float, Lam: float, b: float, w_o: float) -> float:
    """The 2 % settling time 4 / min(-Re s) of the loop with the observer, the roots of rule 3's
    cubic ``J s^3 + (K + b) s^2 + K Lambda s + w_o K Lambda`` (inf where one is not stable)."""
    r = np.roots([J, K + b, K * Lam, w_o * K * Lam])
    slow = float(np.min(-r.real))
    return 4.0 / slow if slow > 0.0 else math.inf


def gaussian_taps(cutoff_hz: np.ndarray, step_s: float, half_max: int | None = None) -> np.ndarray:
    """(n, 2M + 1) taps of each joint's zero-phase Gaussian Q filter on a grid of ``step_s``,
    truncated at 3 sigma and normalised to unit DC gain (a common M for all joints)."""
    sig = np.array([gaussian_sigma(c) for c in np.atleast_1d(cutoff_hz)]) / step_s
    M = int(math.ceil(3.0 * sig.max()))
    if half_max is not None:
        M = min(M, half_max)
    m = np.arange(-M, M + 1)
    h = np.exp(-0.5 * (m[None, :] / np.maximum(sig[:, None], 1e-9)) ** 2)
    h[np.abs(m)[None, :] > np.ceil(3.0 * sig[:, None])] = 0.0
    return h / h.sum(axis=1, keepdims=True)
