"""Independent SciPy reference implementation of the RHex-SLIP hybrid model.

Seipel, Lin & Holmes, "RHex-SLIP: A Model of the Robotic Hexapod RHex in the Sagittal Plane",
written to the conventions of docs/MODEL.md (binding).  It is meant as (1) a cross-check of the
fast core's numbers and (2) the "plain researcher" speed baseline, so it is deliberately written
the straightforward way: scipy.integrate.solve_ivp (DOP853, 8th order, because the cross-check
needs tight tolerances) over one continuous mode at a time, with terminal event functions for
touchdown / liftoff / arming / fall, and the integration split at every clock corner (known
times where the reference rate changes).

State x = (y, z, ydot, zdot).  Each tripod j = 0 (tripod 1), 1 (tripod 2) carries a discrete
mode: {"stance": bool, "p": foot y (stance only), "armed": bool}.

Run `python scipy_model.py` for the fixed points of all gaits, the self checks and timings.
"""
import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

TWO_PI = 2.0 * math.pi

# Paper Tables 1-2.  k and c are per leg; a tripod has 3 legs (eq 11).
PARAMS = dict(g=9.8, m=7.0, zeta0=0.17, k=1500.0, c=17.5,
              N=33.0, eta=0.80, V_s=25.0, R_a=1.65, R_amp=0.44, K_t=0.0160, K_s=0.625)


def _gait(t_c, duty, phi_s, phi_o, K_p, K_d):
    return dict(t_c=t_c, duty=duty, phi_s=phi_s, phi_o=phi_o, K_p=K_p, K_d=K_d)


# Paper Table 3.  Jogging uses t_c = 0.53 (the printed 0.23 is kept as jogging_table3).
GAITS = {
    "slow_walking": _gait(0.9, 0.69, 0.60, -0.15, 24.0, 0.67),
    "medium_walking": _gait(0.80, 0.69, 0.61, -0.15, 24.0, 0.67),
    "jogging": _gait(0.53, 0.32, 0.70, 0.22, 34.2, 1.19),
    "jogging_table3": _gait(0.23, 0.32, 0.70, 0.22, 34.2, 1.19),
    "running": _gait(0.44, 0.39, 0.84, 0.10, 18.4, 0.42),
}

# Robot's measured average speed (Table 3), used as the settling start speed.
ROBOT_SPEED = {"slow_walking": 0.34, "medium_walking": 0.36, "jogging": 0.58,
               "jogging_table3": 0.58, "running": 1.47}

LO_RULES = ("vertical_force", "leg_force", "literal_eq14", "rest_length")
METHOD = "DOP853"

# A guard counts as "has been positive" (armed) only above this dead band (relative to its
# scale).  Needed because some guards are zero by construction at the instant they start
# (rest_length at touchdown, F_z at touchdown when c = 0 and torque is off): round-off must not
# decide whether they are armed.  Arming during integration is the crossing of guard = eps.
ARM_EPS = 1e-12

# Fall criteria (MODEL.md brief): COM height, stance hip below foot, leg too short.
Z_FALL = 0.02
ZETA_FALL_FRAC = 0.3

CORNER_EPS = 1e-12  # segments shorter than this are treated as "already at the corner"


class Fall(RuntimeError):
    """The robot fell (or the hybrid run could not continue)."""


# --------------------------------------------------------------------------------------------
# Clock (Sec 2.1, Fig 4)
# --------------------------------------------------------------------------------------------
def clock_piece(gait, tripod, t):
    """Linear piece of tripod `tripod`'s reference containing time t.

    Returns (t_a, t_b, phi_a, rate): phi_r(s) = phi_a + rate (s - t_a) on [t_a, t_b).
    Tripod 1's cycle k is [k t_c, (k+1) t_c): recirculation from c + phi_s/2 (+2 pi k) up to
    c - phi_s/2 + 2 pi (k+1), then the slow sweep up to c + phi_s/2 + 2 pi (k+1), where the sweep's
    centre c is -phi_o (a positive offset moves the sweep towards the foot ahead, the default
    reading) or +phi_o with gait["phi_o_positive"] = "behind".
    Tripod 2 is tripod 1 delayed by t_c / 2.  Callers pass a segment midpoint so that a time
    at a corner never picks the wrong side.
    """
    t_c, phi_s = gait["t_c"], gait["phi_s"]
    phi_o = gait["phi_o"] if gait.get("phi_o_positive", "ahead") == "behind" else -gait["phi_o"]
    t_s = gait["duty"] * t_c
    t_r = t_c - t_s
    delay = 0.5 * t_c if tripod == 1 else 0.0
    tt = t - delay
    k = math.floor(tt / t_c)
    u = tt - k * t_c
    if u < t_r:
        t_a = k * t_c
        return (t_a + delay, t_a + t_r + delay, phi_o + 0.5 * phi_s + TWO_PI * k,
                (TWO_PI - phi_s) / t_r)
    t_a = k * t_c + t_r
    return (t_a + delay, (k + 1) * t_c + delay, phi_o - 0.5 * phi_s + TWO_PI * (k + 1),
            phi_s / t_s)


def phi_ref(gait, tripod, t):
    """Reference angle (continuous, so the side of a corner does not matter)."""
    t_a, _, phi_a, rate = clock_piece(gait, tripod, t)
    return phi_a + rate * (t - t_a)


def next_corner(gait, t):
    """First clock corner (of either tripod) strictly after t."""
    t_c = gait["t_c"]
    t_r = t_c - gait["duty"] * t_c
    best = math.inf
    for off in (0.0, t_r, 0.5 * t_c, t_r + 0.5 * t_c):
        c = off + (math.floor((t - off) / t_c) + 1) * t_c
        if c - t <= CORNER_EPS:
            c += t_c
        best = min(best, c)
    return best


def slow_sweep_tau(gait, t):
    """t minus the start of tripod 1's nearest slow sweep (starts at k t_c + t_c - t_s)."""
    t_c = gait["t_c"]
    t_r = t_c - gait["duty"] * t_c
    return t - t_r - round((t - t_r) / t_c) * t_c


def wrap_pi(a):
    """Wrap an angle to (-pi, pi]."""
    return a - TWO_PI * math.ceil((a - math.pi) / TWO_PI)


# --------------------------------------------------------------------------------------------
# Model: forces, guards, vector field
# --------------------------------------------------------------------------------------------
class Model:
    """Constants of one run (parameters, gait, liftoff rule, conservative switch)."""

    def __init__(self, gait, lo_rule="vertical_force", conservative=False, params=PARAMS):
        if lo_rule not in LO_RULES:
            raise ValueError(f"unknown lo_rule {lo_rule!r}; use one of {LO_RULES}")
        P = params
        self.gait = gait
        self.lo_rule = lo_rule
        self.conservative = conservative
        self.g, self.m, self.zeta0, self.k = P["g"], P["m"], P["zeta0"], P["k"]
        # Conservative limit (energy check): no damping and no motor torque.
        self.c = 0.0 if conservative else P["c"]
        self.V_s, self.R_a, self.R_amp, self.K_s = P["V_s"], P["R_a"], P["R_amp"], P["K_s"]
        self.torque_gain = P["eta"] * P["N"] * P["K_t"]
        self.K_p, self.K_d = gait["K_p"], gait["K_d"]
        # Scale of the liftoff guard, for the arming dead band.
        self.guard_scale = self.zeta0 if lo_rule == "rest_length" else self.m * self.g

    # eqs 8-10 with the restoring PD sign of MODEL.md
    def motor_torque(self, phi, phidot, phi_r, phidot_r):
        if self.conservative:
            return 0.0
        V = self.K_p * wrap_pi(phi_r - phi) + self.K_d * (phidot_r - phidot)
        d = math.copysign(min(1.0, abs(V) / self.V_s), V)
        return self.torque_gain * (d * self.V_s - self.K_s * phidot) / (self.R_a + d * d * self.R_amp)

    # eqs 1-3, 5-7, 11: force of one stance tripod with foot at (p, 0)
    def tripod_force(self, x, p, phi_r, phidot_r):
        """Returns (F_y, F_z, f_k, zeta) of a stance tripod."""
        qy, qz, vy, vz = x[0] - p, x[1], x[2], x[3]
        zeta2 = qy * qy + qz * qz
        zeta = math.sqrt(zeta2)
        zetadot = (qy * vy + qz * vz) / zeta
        phi = math.atan2(qy, qz)
        phidot = (qz * vy - qy * vz) / zeta2
        f_k = self.k * (self.zeta0 - zeta) - self.c * zetadot
        tau = self.motor_torque(phi, phidot, phi_r, phidot_r)
        Fy = 3.0 * (f_k * qy / zeta + tau * qz / zeta2)
        Fz = 3.0 * (f_k * qz / zeta - tau * qy / zeta2)
        return Fy, Fz, f_k, zeta

    def liftoff_guard(self, t, x, p, piece):
        """Liftoff switching function of a stance tripod (MODEL.md 'Events')."""
        t_a, _, phi_a, rate = piece
        Fy, Fz, f_k, zeta = self.tripod_force(x, p, phi_a + rate * (t - t_a), rate)
        rule = self.lo_rule
        if rule == "vertical_force":
            return Fz
        if rule == "leg_force":
            return f_k
        if rule == "literal_eq14":
            return Fz - self.m * self.g
        return self.zeta0 - zeta  # rest_length

    def touchdown_guard(self, t, x, piece):
        """s_TD = z - zeta0 cos phi_r: height of a flight foot on the clock (eqs 4, 13)."""
        t_a, _, phi_a, rate = piece
        return x[1] - self.zeta0 * math.cos(phi_a + rate * (t - t_a))

    def rhs(self, t, x, tripods, pieces):
        """Newton's law (eq 12) for the current mode; flight tripods exert no force."""
        ay, az = 0.0, -self.g
        for mode, (t_a, _, phi_a, rate) in zip(tripods, pieces):
            if mode["stance"]:
                Fy, Fz, _, _ = self.tripod_force(x, mode["p"], phi_a + rate * (t - t_a), rate)
                ay += Fy / self.m
                az += Fz / self.m
        return np.array([x[2], x[3], ay, az])

    def energy(self, x, tripods):
        """Kinetic + gravity + spring energy of the stance tripods (3 legs each)."""
        E = 0.5 * self.m * (x[2] ** 2 + x[3] ** 2) + self.m * self.g * x[1]
        for mode in tripods:
            if mode["stance"]:
                zeta = math.hypot(x[0] - mode["p"], x[1])
                E += 3.0 * 0.5 * self.k * (self.zeta0 - zeta) ** 2
        return E


# --------------------------------------------------------------------------------------------
# Discrete transitions
# --------------------------------------------------------------------------------------------
def touch_down(model, tripods, j, t, x, piece):
    """Fix the foot where the clock leg meets the ground: the leg starts at rest length."""
    t_a, _, phi_a, rate = piece
    phi_r = phi_a + rate * (t - t_a)
    tripods[j] = {"stance": True, "p": x[0] - model.zeta0 * math.sin(phi_r), "armed": False}
    tripods[j]["armed"] = model.liftoff_guard(t, x, tripods[j]["p"], piece) > ARM_EPS * model.guard_scale


def lift_off(model, tripods, j, t, x, piece, counts):
    """Put the leg back on the clock; a foot left below ground is disarmed until it rises."""
    armed = model.touchdown_guard(t, x, piece) > ARM_EPS * model.zeta0
    if not armed:
        counts["liftoff_below_ground"] += 1
    tripods[j] = {"stance": False, "p": None, "armed": armed}


def section_state(gait, t, x, tripods):
    """Tripod-1 touchdown section coordinates (Sec 3.1) plus the raw state."""
    y, z, ydot, zdot = (float(v) for v in x)
    p_rel = tripods[1]["p"] - y if tripods[1]["stance"] else None
    return {"t": t, "v": math.hypot(ydot, zdot), "delta": math.atan2(zdot, ydot),
            "tau": slow_sweep_tau(gait, t), "p_rel": p_rel,
            "y": y, "z": z, "ydot": ydot, "zdot": zdot}


def _event(fun, direction):
    fun.terminal = True
    fun.direction = direction
    return fun


def build_events(model, tripods, pieces):
    """Terminal events of the current mode, each tagged (kind, tripod)."""
    events, tags = [], []
    zf = ZETA_FALL_FRAC * model.zeta0

    def add(fn, direction, tag):
        events.append(_event(fn, direction))
        tags.append(tag)

    def add_guard(g, armed, eps, kind, j):
        """An armed guard fires falling through zero; an unarmed one arms rising through eps."""
        if armed:
            add(g, -1, (kind, j))
        else:
            add(lambda t, x, g=g, eps=eps: g(t, x) - eps, +1, ("arm_" + kind, j))

    add(lambda t, x: x[1] - Z_FALL, -1, ("fall_z", None))
    for j, (mode, piece) in enumerate(zip(tripods, pieces)):
        if mode["stance"]:
            p = mode["p"]
            g = lambda t, x, p=p, pc=piece: model.liftoff_guard(t, x, p, pc)  # noqa: E731
            add_guard(g, mode["armed"], ARM_EPS * model.guard_scale, "liftoff", j)
            add(lambda t, x: x[1], -1, ("fall_qz", j))
            add(lambda t, x, p=p: math.hypot(x[0] - p, x[1]) - zf, -1, ("fall_zeta", j))
        else:
            s = lambda t, x, pc=piece: model.touchdown_guard(t, x, pc)  # noqa: E731
            add_guard(s, mode["armed"], ARM_EPS * model.zeta0, "touchdown", j)
    return events, tags


def corner_jumps(model, tripods, t, x, left, right, counts):
    """Re-evaluate guards on both sides of a clock corner (MODEL.md 'Events').

    The liftoff guards that contain the motor torque jump with phidot_r.  A guard > 0 just
    before and <= 0 just after fires at the corner; one that becomes > 0 arms.
    Returns the tripods that touched down here (tripod 0's touchdown is a section point).
    """
    fired = []
    for j, mode in enumerate(tripods):
        if mode["stance"]:
            eps = ARM_EPS * model.guard_scale
            g_left = model.liftoff_guard(t, x, mode["p"], left[j])
            g_right = model.liftoff_guard(t, x, mode["p"], right[j])
            if mode["armed"] and g_left > 0.0 and g_right <= 0.0:
                lift_off(model, tripods, j, t, x, right[j], counts)
                counts["liftoffs"] += 1
                counts["corner_liftoffs"] += 1
            elif not mode["armed"] and g_right > eps:
                mode["armed"] = True
                counts["arms"] += 1
        else:
            # s_TD is continuous at corners; this only catches round-off at the boundary.
            s = model.touchdown_guard(t, x, right[j])
            if mode["armed"] and s <= 0.0:
                touch_down(model, tripods, j, t, x, right[j])
                counts["touchdowns"] += 1
                fired.append(j)
            elif not mode["armed"] and s > ARM_EPS * model.zeta0:
                mode["armed"] = True
                counts["arms"] += 1
    return fired


# --------------------------------------------------------------------------------------------
# Hybrid integration
# --------------------------------------------------------------------------------------------
def run_hybrid(model, t, x, tripods, n_touchdowns, rtol, atol, max_step=None, record=None,
               max_cycles_per_touchdown=5):
    """Integrate from (t, x, tripods) through n_touchdowns tripod-1 touchdowns.

    Returns (sections, counts, fall) where sections[0] is the start state and fall is None or a
    string naming why the run stopped early.  If `record` is a list, (t, x, modes, label) is
    appended at every segment end and after every transition (used by the energy check).
    """
    gait = model.gait
    x = np.asarray(x, dtype=float)
    counts = dict(nfev=0, solve_ivp_calls=0, touchdowns=0, liftoffs=0, corner_liftoffs=0,
                  liftoff_below_ground=0, arms=0)
    sections = [section_state(gait, t, x, tripods)]
    step_opts = dict(method=METHOD, rtol=rtol, atol=atol)
    if max_step is not None:
        step_opts["max_step"] = max_step
    t_last_td = t
    t_b = next_corner(gait, t)  # the pending corner; only advanced once it has been processed

    def snapshot(label):
        if record is not None:
            record.append((t, x.copy(), [dict(m) for m in tripods], label))

    while len(sections) - 1 < n_touchdowns:
        if t - t_last_td > max_cycles_per_touchdown * gait["t_c"]:
            return sections, counts, "no_touchdown"
        pieces = [clock_piece(gait, j, 0.5 * (t + t_b)) for j in (0, 1)]
        if t_b - t > CORNER_EPS:  # else an event landed on the corner: just process the corner
            events, tags = build_events(model, tripods, pieces)
            # (not solve_ivp's args=: it would be passed to the event functions too)
            sol = solve_ivp(lambda s, xs: model.rhs(s, xs, tripods, pieces), (t, t_b), x,  # noqa: B023 (used at once)
                            events=events, **step_opts)
            counts["nfev"] += sol.nfev
            counts["solve_ivp_calls"] += 1
            if sol.status < 0:
                return sections, counts, "integration_failed: " + sol.message
            if sol.status == 1:
                i = next(i for i, te in enumerate(sol.t_events) if len(te))
                t, x = float(sol.t_events[i][0]), np.array(sol.y_events[i][0])
                kind, j = tags[i]
                snapshot("before_" + kind)
                if kind.startswith("fall"):
                    return sections, counts, kind
                if kind == "touchdown":
                    touch_down(model, tripods, j, t, x, pieces[j])
                    counts["touchdowns"] += 1
                    if j == 0:
                        sections.append(section_state(gait, t, x, tripods))
                        t_last_td = t
                elif kind == "liftoff":
                    lift_off(model, tripods, j, t, x, pieces[j], counts)
                    counts["liftoffs"] += 1
                else:  # arm_liftoff / arm_touchdown: the guard has now been positive
                    tripods[j]["armed"] = True
                    counts["arms"] += 1
                snapshot("after_" + kind)
                continue
            x = sol.y[:, -1].copy()
        t = t_b
        snapshot("corner")
        t_after = next_corner(gait, t_b)
        right = [clock_piece(gait, j, 0.5 * (t_b + t_after)) for j in (0, 1)]
        for j in corner_jumps(model, tripods, t, x, pieces, right, counts):
            if j == 0 and len(sections) - 1 < n_touchdowns:
                sections.append(section_state(gait, t, x, tripods))
                t_last_td = t
        snapshot("after_corner")
        t_b = t_after
    return sections, counts, None


def _check_start(x, tripods, zeta0):
    if x[1] <= Z_FALL:
        return "fall_z"
    for mode in tripods:
        if mode["stance"] and math.hypot(x[0] - mode["p"], x[1]) < ZETA_FALL_FRAC * zeta0:
            return "fall_zeta"
    return None


def start_tripod1(model, t0, v, delta):
    """Tripod-1 touchdown at t0 with the leg on its clock: r = (0, zeta0 cos phi_1)."""
    gait = model.gait
    phi1 = phi_ref(gait, 0, t0)
    x = np.array([0.0, model.zeta0 * math.cos(phi1), v * math.cos(delta), v * math.sin(delta)])
    piece = clock_piece(gait, 0, 0.5 * (t0 + next_corner(gait, t0)))
    tripods = [None, None]
    touch_down(model, tripods, 0, t0, x, piece)  # foot at -zeta0 sin phi_1
    return x, tripods


def set_tripod2(model, tripods, t0, x, p2=None):
    """Tripod 2 in stance at foot p2 (armed iff its guard is positive), or else in flight
    (armed iff its clock foot is above ground)."""
    gait = model.gait
    piece = clock_piece(gait, 1, 0.5 * (t0 + next_corner(gait, t0)))
    if p2 is not None:
        armed = model.liftoff_guard(t0, x, p2, piece) > ARM_EPS * model.guard_scale
        tripods[1] = {"stance": True, "p": p2, "armed": armed}
    else:
        armed = model.touchdown_guard(t0, x, piece) > ARM_EPS * model.zeta0
        tripods[1] = {"stance": False, "p": None, "armed": armed}


def simulate(gait, speed, heading, phase=0.0, n_touchdowns=20, lo_rule="vertical_force",
             rtol=1e-10, atol=1e-12, max_step=None, conservative=False, record=None):
    """Simulate from MODEL.md's starting state through n_touchdowns tripod-1 touchdowns.

    gait: a GAITS key or a gait dict.  conservative=True switches the motor torque off and sets
    c = 0 (energy check).  Returns a dict with
      sections: tripod-1 touchdown states (dicts t, v, delta, tau, p_rel, y, z, ydot, zdot);
                sections[0] is the starting touchdown, then n_touchdowns more;
      counts:   nfev (rhs evaluations), solve_ivp_calls, touchdowns, liftoffs, corner_liftoffs,
                liftoff_below_ground, arms;
      fall:     None, or why the run stopped early (fall_z, fall_qz, fall_zeta, no_touchdown).
    """
    gait = GAITS[gait] if isinstance(gait, str) else gait
    model = Model(gait, lo_rule, conservative)
    t_c = gait["t_c"]
    t0 = t_c - gait["duty"] * t_c + phase
    x, tripods = start_tripod1(model, t0, speed, heading)
    # Tripod 2 is in stance iff its clock foot is at or below ground; the foot is then where
    # the clock direction meets the ground.
    phi2 = phi_ref(gait, 1, t0)
    p2 = None
    if x[1] - model.zeta0 * math.cos(phi2) <= 0.0:
        p2 = x[0] - x[1] * math.tan(phi2)
    set_tripod2(model, tripods, t0, x, p2)
    if record is not None:
        record.append((t0, x.copy(), [dict(m) for m in tripods], "start"))
    fall = _check_start(x, tripods, model.zeta0)
    if fall:
        return {"sections": [section_state(gait, t0, x, tripods)], "counts": {}, "fall": fall}
    sections, counts, fall = run_hybrid(model, t0, x, tripods, n_touchdowns, rtol, atol,
                                        max_step, record)
    return {"sections": sections, "counts": counts, "fall": fall}


# --------------------------------------------------------------------------------------------
# Stride map and fixed points
# --------------------------------------------------------------------------------------------
def section_coords(s):
    """(v, delta, tau[, p_rel]) of a section-state dict."""
    c = [s["v"], s["delta"], s["tau"]]
    if s["p_rel"] is not None:
        c.append(s["p_rel"])
    return np.array(c)


def section_map(gait, x, lo_rule="vertical_force", rtol=1e-10, atol=1e-12, full=False,
                max_step=None):
    """Stride map P: tripod-1 touchdown (v, delta, tau[, p_rel]) -> next tripod-1 touchdown.

    The start is at t0 = (t_c - t_s) + tau in clock cycle 0, y = 0.  Raises Fall if the stride
    does not complete.  With full=True also returns the raw next section dict and the counts
    (the distance travelled is its "y", the stride time its "t" - t0).
    """
    gait = GAITS[gait] if isinstance(gait, str) else gait
    model = Model(gait, lo_rule)
    v, delta, tau = float(x[0]), float(x[1]), float(x[2])
    t0 = gait["t_c"] - gait["duty"] * gait["t_c"] + tau
    xs, tripods = start_tripod1(model, t0, v, delta)
    set_tripod2(model, tripods, t0, xs, xs[0] + float(x[3]) if len(x) > 3 else None)
    fall = _check_start(xs, tripods, model.zeta0)
    if fall:
        raise Fall(fall)
    sections, counts, fall = run_hybrid(model, t0, xs, tripods, 1, rtol, atol, max_step)
    if fall:
        raise Fall(fall)
    nxt = sections[-1]
    out = section_coords(nxt)
    if full:
        return out, nxt, t0, counts
    return out


def detect_period(states, tol=1e-6):
    """Smallest n <= len/2 such that the last section states repeat with period n, else None."""
    xs = [section_coords(s) for s in states]
    for n in range(1, len(xs) // 2 + 1):
        if all(len(xs[-1 - i]) == len(xs[-1 - i - n]) and
               np.max(np.abs(xs[-1 - i] - xs[-1 - i - n])) < tol for i in range(n)):
            return n
    return None


def _fd_jacobian(gait, x, Px, lo_rule, rtol, atol, h=1e-6, max_step=None):
    """Forward-difference Jacobian of P at x (steps scaled to each coordinate)."""
    n = len(x)
    J = np.empty((n, n))
    for i in range(n):
        dx = h * max(1.0, abs(x[i]))
        xp = x.copy()
        xp[i] += dx
        Pxp = section_map(gait, xp, lo_rule, rtol, atol, max_step=max_step)
        if len(Pxp) != n:
            raise Fall("section dimension changes under perturbation")
        J[:, i] = (Pxp - Px) / dx
    return J


def fixed_point(gait, lo_rule="vertical_force", rtol=1e-10, atol=1e-12, n_settle=40,
                tol=1e-10, max_newton=20, speed=None, verbose=False, max_step=None):
    """Settle n_settle strides from the robot speed, then Newton on P(x) - x.

    Returns a dict: converged (bool), x (fixed point or last state), residual (inf-norm of
    P(x) - x), mean_speed (distance / stride time over the periodic stride), period (stride
    time), eigenvalues (of the FD Jacobian of P), settle_spread (|x_40 - x_39|), last_states
    (the settled section states, useful when the gait is not period-1), fall, newton_iters,
    wall time and rhs count of the settling run.
    """
    name = gait if isinstance(gait, str) else None
    gdict = GAITS[gait] if isinstance(gait, str) else gait
    v0 = speed if speed is not None else ROBOT_SPEED.get(name, 0.5)
    out = {"gait": name, "lo_rule": lo_rule, "converged": False, "fall": None}
    t_wall = time.perf_counter()
    sim = simulate(gdict, v0, 0.0, 0.0, n_touchdowns=n_settle, lo_rule=lo_rule,
                   rtol=rtol, atol=atol, max_step=max_step)
    t_wall = time.perf_counter() - t_wall
    secs = sim["sections"]
    out.update(settle_wall_per_stride=t_wall / max(1, len(secs) - 1),
               settle_nfev_per_stride=sim["counts"].get("nfev", 0) / max(1, len(secs) - 1),
               last_states=secs[-12:], fall=sim["fall"], settle_strides=len(secs) - 1)
    if sim["fall"]:
        out["x"] = section_coords(secs[-1])
        out["fall"] = f"fell during settling after {len(secs) - 1} strides ({sim['fall']})"
        return out
    out["settled_period"] = detect_period(secs[-12:])
    x = section_coords(secs[-1])
    prev = section_coords(secs[-2])
    out["settle_spread"] = float(np.max(np.abs(x - prev))) if len(prev) == len(x) else math.inf
    try:
        for it in range(max_newton + 1):
            Px, nxt, t0, _ = section_map(gdict, x, lo_rule, rtol, atol, full=True,
                                         max_step=max_step)
            if len(Px) != len(x):
                raise Fall("section dimension changes (p_rel appears/disappears)")
            r = Px - x
            res = float(np.max(np.abs(r)))
            out.update(x=x, residual=res, newton_iters=it,
                       mean_speed=nxt["y"] / (nxt["t"] - t0), period=nxt["t"] - t0)
            if verbose:
                print(f"    newton {it}: residual {res:.3e}", flush=True)
            if res <= tol:
                out["converged"] = True
                break
            if it == max_newton:
                break
            J = _fd_jacobian(gdict, x, Px, lo_rule, rtol, atol, max_step=max_step)
            x = x - np.linalg.solve(J - np.eye(len(x)), r)
        if out["converged"]:
            J = _fd_jacobian(gdict, x, Px, lo_rule, rtol, atol, max_step=max_step)
            out["eigenvalues"] = np.linalg.eigvals(J)
    except (Fall, np.linalg.LinAlgError) as e:
        out["fall"] = f"newton: {e}"
    return out


# --------------------------------------------------------------------------------------------
# Self checks
# --------------------------------------------------------------------------------------------
def conservative_energy_check(gait="running", speed=0.6, heading=-0.3, phase=0.0,
                              n_touchdowns=6, lo_rule="vertical_force", rtol=1e-13, atol=1e-15):
    """Torque off and c = 0: kinetic + gravity + 3 * 0.5 k (zeta0 - zeta)^2 per stance tripod
    must be conserved through touchdowns (leg at rest length) and liftoffs (vertical_force
    with no torque lifts off at f_k = 0, i.e. at rest length).  Returns a summary dict."""
    gdict = GAITS[gait]
    model = Model(gdict, lo_rule, conservative=True)
    rec = []
    sim = simulate(gdict, speed, heading, phase, n_touchdowns=n_touchdowns, lo_rule=lo_rule,
                   rtol=rtol, atol=atol, conservative=True, record=rec)
    E = np.array([model.energy(x, modes) for (_, x, modes, _) in rec])
    c = sim["counts"]
    return {"gait": gait, "E0": E[0], "max_rel_drift": float(np.max(np.abs(E - E[0])) / abs(E[0])),
            "n_points": len(E), "touchdowns": c.get("touchdowns", 0),
            "liftoffs": c.get("liftoffs", 0), "fall": sim["fall"],
            "t_end": rec[-1][0] - rec[0][0]}


def tolerance_check(gait, lo_rule="vertical_force", fp=None, factor=100.0):
    """Fixed point at (rtol, atol) = (1e-10, 1e-12) vs 100x tighter: max coordinate change."""
    if fp is None:
        fp = fixed_point(gait, lo_rule)
    if not fp["converged"]:
        return None
    x = fp["x"]
    rtol, atol = 1e-10 / factor, 1e-12 / factor
    # Newton from the loose fixed point with the tight tolerances (no re-settling needed).
    for _ in range(10):
        Px = section_map(gait, x, lo_rule, rtol, atol)
        r = Px - x
        if np.max(np.abs(r)) <= 1e-12:
            break
        J = _fd_jacobian(gait, x, Px, lo_rule, rtol, atol)
        x = x - np.linalg.solve(J - np.eye(len(x)), r)
    return {"max_change": float(np.max(np.abs(x - fp["x"]))), "x_tight": x,
            "residual_tight": float(np.max(np.abs(r)))}


# --------------------------------------------------------------------------------------------
def _fmt(x):
    return "(" + ", ".join(f"{v:.10f}" for v in x) + ")"


def main(argv):
    rules = argv[1:] or ["vertical_force"]
    order = ["jogging", "running", "medium_walking", "slow_walking", "jogging_table3"]
    print(f"SciPy RHex-SLIP reference, solve_ivp {METHOD}, rtol=1e-10, atol=1e-12")
    print("section coordinates: (v [m/s], delta [rad], tau [s][, p_rel [m]])")
    fps = {}
    for rule in rules:
        print(f"\n=== liftoff rule: {rule}")
        for name in order:
            fp = fixed_point(name, rule)
            print(f"{name}: ", end="")
            if rule == rules[0]:
                fps[name] = fp
            if "settled_period" not in fp:  # fell while settling
                print(f"NO fixed point: {fp['fall']}")
                continue
            if fp["converged"]:
                print(f"Newton converged ({fp['newton_iters']} Newton steps after"
                      f" {fp['settle_strides']} settling strides, settle spread"
                      f" {fp['settle_spread']:.1e})")
            else:
                per = fp["settled_period"]
                print("Newton did NOT converge" + (f" [{fp['fall']}]" if fp["fall"] else "")
                      + ("; settled orbit is not period-1" if per != 1 else "")
                      + (f" (period-{per} orbit)" if per and per > 1 else
                         " (no period <= 6 detected)" if per is None else ""))
            print(f"   x* = {_fmt(fp['x'])}   residual {fp.get('residual', math.nan):.2e}")
            if fp["converged"]:
                print(f"   mean speed {fp['mean_speed']:.8f} m/s, stride period {fp['period']:.10f} s"
                      f" (robot {ROBOT_SPEED[name]} m/s)")
                print("   |eig DP| = " + ", ".join(f"{abs(e):.4f}" for e in fp["eigenvalues"]))
            else:
                for st in fp["last_states"][-6:]:
                    print("     last section states: " + _fmt(section_coords(st)))
            print(f"   wall time per simulated stride {1e3 * fp['settle_wall_per_stride']:.1f} ms"
                  f" ({fp['settle_nfev_per_stride']:.0f} rhs evaluations per stride)")
    print("\n=== conservative energy check (torque off, c = 0, rtol=1e-13, atol=1e-15)")
    # Without torque the model is a passive clock-placed SLIP and soon falls; these starts
    # keep it going for several strides (single stance with flight, and double stance).
    for name, v, h, ph in (("running", 0.6, -0.3, 0.0), ("medium_walking", 0.3, -0.6, 0.05)):
        ec = conservative_energy_check(name, v, h, ph)
        print(f"{name} (v={v}, heading={h}, phase={ph}): {ec['touchdowns']} touchdowns, {ec['liftoffs']} liftoffs over "
              f"{ec['t_end']:.3f} s, max relative energy drift {ec['max_rel_drift']:.2e}"
              + (f" (stopped: {ec['fall']})" if ec["fall"] else ""))
    print(f"\n=== tolerance check ({rules[0]}: fixed point at 100x tighter rtol/atol)")
    for name in ("jogging", "running", "medium_walking", "slow_walking"):
        tc = tolerance_check(name, rules[0], fp=fps[name])
        print(f"{name}: " + ("no fixed point" if tc is None else
                             f"max change {tc['max_change']:.2e} (tight residual {tc['residual_tight']:.1e})"))


if __name__ == "__main__":
    main(sys.argv)
