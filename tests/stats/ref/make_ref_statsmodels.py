#!/usr/bin/python3
"""Reference values for tests/stats/test_sn_regression.c from statsmodels (Debian's
python3-statsmodels 0.13.5, numpy 1.24, scipy 1.10), written to statsmodels_ref.csv.

1. OLS on a stored set without run-outs (blind_covariate_1000.csv): log10 N on s_max, material,
   clinker_ratio, pore_fraction and the factor curing_regime (treatment contrasts, sorted first
   level the reference). Without run-outs the censored ML fit is least squares, so uhpc must give
   the same coefficients and log-likelihood; its ML standard errors are the OLS ones times
   sqrt((n - p) / n) (sigma^2 = RSS / n instead of RSS / (n - p)). Also: the F tests of nested
   models (compare_f_test) that the selection's small-sample LR form must equal, and the
   leave-one-out (PRESS) residuals behind the LOO error.
2. Censored normal ML of log10 N (failures: log density, run-outs: log upper tail) on the stored
   sets runouts.csv and factor.csv with statsmodels' GenericLikelihoodModel: an independent
   optimiser (Newton, numerical derivatives) for the same likelihood R's survreg maximises.

Run from this folder:  /usr/bin/python3 make_ref_statsmodels.py
"""
import csv
import math
import warnings

import numpy as np
import scipy.stats as st
import statsmodels
import statsmodels.api as sm
from statsmodels.base.model import GenericLikelihoodModel

warnings.simplefilter("ignore")  # GenericLikelihoodModel's notes on df; convergence is asserted
rows = []


def add(set_, quantity, name, value):
    rows.append((set_, quantity, name, "%.12g" % value))


def read(path):
    with open(path, newline="") as fp:
        return list(csv.DictReader(fp))


def design(d, terms):
    """intercept + terms; a string column gives one 0/1 column per non-reference level"""
    cols, names = [np.ones(len(d))], ["(Intercept)"]
    for t in terms:
        v = [r[t] for r in d]
        try:
            cols.append(np.array([float(x) for x in v]))
            names.append(t)
        except ValueError:
            for lev in sorted(set(v))[1:]:
                cols.append(np.array([1.0 if x == lev else 0.0 for x in v]))
                names.append(t + lev)
    return np.column_stack(cols), names


# ---- 1. OLS, no run-outs
d = read("blind_covariate_1000.csv")
assert all(r["runout"] == "0" for r in d)
y = np.log10([float(r["cycles_to_failure"]) for r in d])
full = ["s_max", "material", "clinker_ratio", "pore_fraction", "curing_regime"]
X, names = design(d, full)
m = sm.OLS(y, X).fit()
for k, nm in enumerate(names):
    add("ols_covariate", "estimate", nm, m.params[k])
    add("ols_covariate", "se_ols", nm, m.bse[k])
add("ols_covariate", "loglik", "", m.llf)
add("ols_covariate", "scale", "", m.scale)
press = m.get_influence().resid_press
add("ols_covariate", "loo_rmse", "", math.sqrt(np.mean(press**2)))
# nested F tests: without pore_fraction (1 df), without curing_regime (2 df)
for drop in ("pore_fraction", "curing_regime"):
    X0, _ = design(d, [t for t in full if t != drop])
    f, p, df = m.compare_f_test(sm.OLS(y, X0).fit())
    add("ols_covariate", "f_test_p", drop, p)
    add("ols_covariate", "f_test_df", drop, df)


# ---- 2. censored normal ML
class CensNormal(GenericLikelihoodModel):
    def __init__(self, y, X, cens):
        super().__init__(y, X)
        self.cens = cens

    def loglike(self, params):
        b, ls = params[:-1], params[-1]
        s = math.exp(ls)
        z = (self.endog - self.exog @ b) / s
        return float(np.sum(np.where(self.cens, st.norm.logsf(z), st.norm.logpdf(z) - ls)))


for set_, terms in (("runouts", ["s_max"]), ("factor", ["s_max", "material", "curing"])):
    d = read(set_ + ".csv")
    y = np.log10([float(r["cycles_to_failure"]) for r in d])
    c = np.array([r["runout"] == "1" for r in d])
    X, names = design(d, terms)
    ols = sm.OLS(y, X).fit()
    start = np.append(ols.params, math.log(math.sqrt(ols.scale)))
    mod = CensNormal(y, X, c)
    mod.exog_names[:] = names  # not used by the fit
    r = mod.fit(start_params=start, method="newton", maxiter=200, tol=1e-12, disp=0)
    r = mod.fit(start_params=r.params, method="bfgs", maxiter=2000, gtol=1e-10, disp=0)
    assert r.mle_retvals["converged"], set_
    assert np.max(np.abs(mod.score(r.params))) < 1e-6, set_
    for k, nm in enumerate(names + ["Log(scale)"]):
        add("cens_" + set_, "estimate", nm, r.params[k])
        add("cens_" + set_, "se", nm, r.bse[k])
    add("cens_" + set_, "loglik", "", r.llf)

with open("statsmodels_ref.csv", "w", newline="") as fp:
    w = csv.writer(fp)
    w.writerow(["set", "quantity", "name", "value"])
    w.writerow(["meta", "versions", "statsmodels %s numpy %s scipy %s"
                % (statsmodels.__version__, np.__version__, __import__("scipy").__version__), 0])
    w.writerows(rows)
