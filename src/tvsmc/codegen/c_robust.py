"""The model term and the bound of the robust laws: H p_hat and gamma_i = D_i + sum_j |H_ij| P_j (as (6)).

Two routes, chosen by the plant:

* the full regressor (two-link arm): ``plant_regressor`` writes H and the law sums
  H p_hat and |H| P over every column, as the compiled Python does (the same bits);
* the terms (rigid trees, which provide ``regressor_terms``): H p_hat = M v' + C v + g by the
  RNEA and only the columns of H with P_j > 0 (a UR5 bounded on its payload mass: 1 of 70),
  which is what the law needs of H. Equal to the full route to rounding (the tree kernels of
  numba are reassociated anyway: the UR5 tests compare to 1e-12).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ctext import CPrecision
from .plant_c import PlantC

__all__ = ["RobustC", "robust_c"]


@dataclass(frozen=True, slots=True)
class RobustC:
    """Pieces of C for est = H p_hat and gamma in a law's step.

    ``decl``: local arrays; ``call``: the plant call; ``terms``: statements inside the law's
    ``for (i ...)`` loop over joints that define ``est`` and ``gamma``; ``tables``: constants;
    ``needs`` / ``cols``: the plant function and (terms route) the columns of H.
    """

    tables: list
    decl: str
    call: str
    terms: str
    needs: tuple
    cols: tuple


def robust_c(plant: PlantC, bounds, k_init: str, v: str, vd: str, P: CPrecision) -> RobustC:
    """est and gamma with ``gamma`` starting at the C expression ``k_init``; the regressor at (v, vd)."""
    fabs, zero = P.fn("fabs"), P.lit(0.0)
    bounds = np.asarray(bounds, dtype=float)
    if "regressor_terms" not in plant.parts:
        tables = [P.table("P_HAT", plant.p_hat, "p_hat, the model's parameters " + ", ".join(plant.parameter_names)
                          + " in H p_hat of (6), (4)", "p_hat"),
                  P.table("P_BOUND", bounds, "P_j, bounds |p_hat_j - p_j| <= P_j in gamma_i = D_i + sum_j |H_ij| P_j "
                                             "of (6)", "P")]
        terms = f"""\
        tvsmc_real est = {zero};
        tvsmc_real gamma = {k_init};
        {{
            int j;
            for (j = 0; j < TVSMC_M; ++j) {{
                est += H[i][j] * P_HAT[j];               /* H p_hat = M_hat v' + C_hat v + g_hat (4) */
                gamma += {fabs}(H[i][j]) * P_BOUND[j];   /* gamma_i = D_i + sum_j |H_ij| P_j */
            }}
        }}
"""
        return RobustC(tables, "tvsmc_real H[TVSMC_N][TVSMC_M];", f"plant_regressor(q, qd, {v}, {vd}, H);", terms,
                       ("regressor",), ())
    cols = tuple(int(j) for j in np.flatnonzero(bounds > 0))
    names = [plant.parameter_names[j] for j in cols]
    tables = []
    loop = ""
    if cols:
        tables.append(P.table("P_BOUND_NZ", bounds[list(cols)], "the bounds P_j > 0, of the parameters "
                              + ", ".join(names) + " (every other P_j = 0)", "P"))
        loop = f"""\
        {{
            int b;
            for (b = 0; b < {len(cols)}; ++b) {{
                gamma += {fabs}(HB[i][b]) * P_BOUND_NZ[b];  /* gamma_i = D_i + sum_j |H_ij| P_j over P_j > 0 */
            }}
        }}
"""
    terms = f"""\
        const tvsmc_real est = est_m[i];  /* H p_hat = M_hat v' + C_hat v + g_hat (4), by the RNEA */
        tvsmc_real gamma = {k_init};
{loop}"""
    if not cols:  # no bound on any parameter: gamma = D, and H p_hat is the inverse dynamics alone
        return RobustC(tables, "tvsmc_real est_m[TVSMC_N];", f"plant_inverse_dynamics(q, qd, {v}, {vd}, est_m);",
                       terms, ("inverse_dynamics",), ())
    decl = f"tvsmc_real est_m[TVSMC_N], HB[TVSMC_N][{len(cols)}];"
    call = f"plant_regressor_terms(q, qd, {v}, {vd}, est_m, HB);"
    return RobustC(tables, decl, call, terms, ("regressor_terms",), cols)
