"""Reference values for crates/magsonde-est/tests/design_power.rs.

Run with Python 3.11, numpy 2.4.6, scipy 1.17.1:

    python3 crates/magsonde-est/tests/reference/nct_reference.py

1. scipy.stats.nct.cdf(t, df, nc): the noncentral t distribution function
   that magsonde_est::design::nct_cdf implements (AS 243 series).
2. The power of the ratio test (magsonde_est::design::ratio_test_power):
   u1 = R^2 (se_amp/Sf2)^2, u2 = R^2 (se_avg/Sf1)^2, Welch-Satterthwaite nu,
   delta = (R - 1)/sqrt(u1 + u2), power = P(|T'(nu, delta)| > t_{1-a/2, nu}),
   computed here with scipy's nct and t.
"""
import numpy as np
from scipy import stats

CDF_CASES = [
    (2.0, 10.0, 1.5), (-1.0, 5.0, 0.5), (0.0, 7.0, 2.0), (3.5, 20.0, -1.0),
    (1.2, 3.0, 4.0), (2.2281, 10.0, 0.0), (10.0, 30.0, 8.0), (-2.0, 15.0, -3.0),
    (2.0, 100.0, 25.0), (1.8, 8.5, -0.3),
]
print("cdf")
for t, df, nc in CDF_CASES:
    print(f"(({t!r}, {df!r}, {nc!r}), {float(stats.nct.cdf(t, df, nc))!r}),")

# (ratio, sf1, se_avg, se_amp, df_avg, df_amp, alpha)
POWER_CASES = [
    (0.9, 82.0, 0.0, 2.0, 10.0, 10.0, 0.05),
    (0.97, 82.0, 1.5, 1.2, 10.0, 10.0, 0.05),
    (1.05, -60.0, 0.8, 2.5, 7.0, 12.0, 0.01),
    (0.99, 82.0, 0.05, 0.5, 10.0, 10.0, 0.05),
]
print("power")
for r, sf1, sea, sep, dfa, dfp, a in POWER_CASES:
    sf1 = abs(sf1)
    sf2 = r * sf1
    u1 = (r * sep / sf2) ** 2
    u2 = (r * sea / sf1) ** 2
    nu = (u1 + u2) ** 2 / (u1 ** 2 / dfp + u2 ** 2 / dfa)
    d = (r - 1) / np.sqrt(u1 + u2)
    c = stats.t.isf(a / 2, nu)
    p = stats.nct.sf(c, nu, d) + stats.nct.cdf(-c, nu, d)
    print(f"(({r}, {sf1}, {sea}, {sep}, {dfa}, {dfp}, {a}), {float(p)!r}, {float(nu)!r}),")
