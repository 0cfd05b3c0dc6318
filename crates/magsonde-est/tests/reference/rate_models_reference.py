"""Reference values for crates/magsonde-est/tests/rate_models.rs.

Independent of magsonde: scipy.optimize.least_squares / curve_fit (absolute_sigma=True),
scipy.optimize.brentq for profile-likelihood limits, scipy.stats.chi2 for p-values.
Run:  python3 rate_models_reference.py   (scipy 1.17.1, numpy 2.4.6 produced the test values)
"""
import numpy as np
from scipy import optimize, stats

f = np.array([2.0, 4.0, 7.0, 10.0, 14.0, 20.0, 28.0])
# 0.93 * first-order(fc = 18 Hz) plus fixed pseudo-noise
R = np.array([0.9285, 0.9225, 0.9115, 0.8617, 0.7921, 0.6812, 0.5353])
sR = np.full(7, 0.004)
P = np.array([0.3092, 0.4233, 0.5706, 0.7052, 0.8893, 1.0452, 1.2009])
sP = np.full(7, 0.01)

def h1(f, g):
    return 1.0 / np.sqrt(1.0 + (f * g) ** 2)

def hb(f, g):
    return 1.0 / np.sqrt(1.0 + (f * g) ** 4)

def pb(f, g):
    x = f * g
    return np.arctan2(np.sqrt(2) * x, 1 - x * x)

def fit(fun, x0):
    r = optimize.least_squares(fun, x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=100000)
    J = r.jac
    cov = np.linalg.inv(J.T @ J)
    return r.x, float(r.fun @ r.fun), np.sqrt(np.diag(cov))

def show(name, x, chi2, se, k, n):
    dof = n - k
    aic = chi2 + 2 * k
    aicc = aic + 2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else None
    bic = chi2 + k * np.log(n)
    plof = stats.chi2.sf(chi2, dof) if dof > 0 else None
    print(f"{name}: x={x.tolist()} se={se.tolist()} chi2={chi2!r} dof={dof} plof={plof!r} aic={aic!r} aicc={aicc!r} bic={bic!r}")

# constant, gain + phase (phi0 free)
def r_const(p):
    return np.concatenate([(R - p[0]) / sR, (P - p[1]) / sP])
xc, c2c, sec = fit(r_const, [0.8, 0.5]); show("constant", xc, c2c, sec, 2, 14)
print("mount_deg", np.degrees(np.arctan(xc[0] * np.tan(np.radians(75.0)))))

# first_order (c = 1), gain + phase; params g, phi0
def r_fo(p):
    return np.concatenate([(R - h1(f, p[0])) / sR, (P - p[1] - np.arctan(f * p[0])) / sP])
xf, c2f, sef = fit(r_fo, [1 / 15, 0.2]); show("first_order", xf, c2f, sef, 2, 14)
print("first_order fc", 1 / xf[0], "se_fc", sef[0] / xf[0] ** 2)

# first_order_scaled, params c, g, phi0
def r_fs(p):
    return np.concatenate([(R - p[0] * h1(f, p[1])) / sR, (P - p[2] - np.arctan(f * p[1])) / sP])
xs, c2s, ses = fit(r_fs, [0.9, 1 / 15, 0.2]); show("first_order_scaled", xs, c2s, ses, 3, 14)
print("scaled fc", 1 / xs[1], "se_fc", ses[1] / xs[1] ** 2)

# Butterworth, params g, phi0
def r_bw(p):
    return np.concatenate([(R - hb(f, p[0])) / sR, (P - p[1] - pb(f, p[0])) / sP])
xb, c2b, seb = fit(r_bw, [1 / 20, 0.2]); show("butterworth", xb, c2b, seb, 2, 14)

# profile-likelihood interval of fc for first_order_scaled: profile over c, phi0 (linear) at fixed g
def prof(g):
    r = optimize.least_squares(lambda p: np.concatenate([(R - p[0] * h1(f, g)) / sR, (P - p[1] - np.arctan(f * g)) / sP]),
                               [0.9, 0.2], method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return float(r.fun @ r.fun)
q = stats.chi2.ppf(0.95, 1)
g0 = xs[1]
glo = optimize.brentq(lambda g: prof(g) - c2s - q, 1e-6, g0, xtol=1e-15)
ghi = optimize.brentq(lambda g: prof(g) - c2s - q, g0, 1.0, xtol=1e-15)
print("scaled profile fc interval", 1 / ghi, 1 / glo)

# boundary LRT constant vs scaled
lam = c2c - c2s
print("LRT", lam, 0.5 * stats.chi2.sf(lam, 1))

# gain-only first order (curve_fit, absolute_sigma) -- fc and its se
popt, pcov = optimize.curve_fit(lambda f, fc: 1 / np.sqrt(1 + (f / fc) ** 2), f, R / 0.93, p0=[15], sigma=sR / 0.93, absolute_sigma=True)
print("gain-only fo on R/0.93: fc", popt[0], "se", np.sqrt(pcov[0, 0]))

# one-sided bound: flat ratios (no roll-off), gain only, scaled model
Rf = np.array([0.8512, 0.8478, 0.8531, 0.8490, 0.8503, 0.8469, 0.8521])
def prof_flat(g):
    h = h1(f, g)
    w = 1 / sR ** 2
    c = np.sum(w * h * Rf) / np.sum(w * h * h)
    return float(np.sum(w * (Rf - c * h) ** 2))
res = optimize.minimize_scalar(prof_flat, bounds=(0, 0.2), method="bounded", options={"xatol": 1e-14})
gmin = res.x if prof_flat(res.x) < prof_flat(0.0) else 0.0
cmin = prof_flat(gmin)
print("flat: gmin", gmin, "chi2min", cmin, "chi2(0)", prof_flat(0.0))
q1 = stats.chi2.ppf(0.90, 1)
gb = optimize.brentq(lambda g: prof_flat(g) - cmin - q1, max(gmin, 1e-9), 1.0, xtol=1e-15)
print("flat one-sided fc >", 1 / gb)

# weak trend, gain only: constant vs first_order_scaled, boundary LRT with a moderate p
Rw = np.array([0.8510, 0.8532, 0.8481, 0.8475, 0.8492, 0.8431, 0.8420])
w = 1 / sR ** 2
cw = np.sum(w * Rw) / np.sum(w)
c2w = float(np.sum(w * (Rw - cw) ** 2))
def prof_w(g):
    h = h1(f, g)
    c = np.sum(w * h * Rw) / np.sum(w * h * h)
    return float(np.sum(w * (Rw - c * h) ** 2))
res = optimize.minimize_scalar(prof_w, bounds=(1e-6, 0.2), method="bounded", options={"xatol": 1e-14})
lamw = c2w - res.fun
print("weak: constant chi2", c2w, "scaled chi2", res.fun, "fc", 1 / res.x, "LRT", lamw, "p", 0.5 * stats.chi2.sf(lamw, 1))
