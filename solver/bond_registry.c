/* The table of bond laws. Adding a law: write solver/laws/bond_<name>.h with its step and check
 * functions, add an id in laws/bond_state.h, a case in laws/bond_dispatch.h and a row here. */
#include "bond_registry.h"
#include "laws/bond_dispatch.h"
#include "uhpc/core.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

const uhpc_bond_law_info uhpc_bond_laws[] = {
    {"elastic", UHPC_BOND_LAW_ELASTIC,
     "linear elastic parallel bond, no damage; breaks by Eqs. 11-12 only for finite strengths",
     uhpc_bond_elastic_check},
    {"rheological", UHPC_BOND_LAW_RHEOLOGICAL,
     "paper's fatigue bond (Figure 7): elastic compression, tension softening (Eq. 4), fatigue "
     "diameter reduction (Eqs. 5-10), breakage (Eqs. 11-12)",
     uhpc_bond_rheological_check},
    {"rheological_compression", UHPC_BOND_LAW_RHEOLOGICAL_COMPRESSION,
     "rheological plus fatigue damage in compression (NOT in the paper): an unloading "
     "down-crossing of |sigma| through ratio_sigma_cfat * sigma_max shrinks the diameter by "
     "(1 - 10^-delta_c) (docs/model.md)",
     uhpc_bond_rheological_compression_check},
};
const int uhpc_bond_nlaws = (int)(sizeof uhpc_bond_laws / sizeof uhpc_bond_laws[0]);

const uhpc_bond_law_info *uhpc_bond_law_find(const char *name)
{
    for (int i = 0; i < uhpc_bond_nlaws; i++)
        if (!strcmp(uhpc_bond_laws[i].name, name))
            return &uhpc_bond_laws[i];
    return NULL;
}

const char *uhpc_bond_law_names(void)
{
    static char buf[256];
    buf[0] = 0;
    for (int i = 0; i < uhpc_bond_nlaws; i++) {
        if (i)
            strncat(buf, ", ", sizeof buf - strlen(buf) - 1);
        strncat(buf, uhpc_bond_laws[i].name, sizeof buf - strlen(buf) - 1);
    }
    return buf;
}

static double field_value(const uhpc_bond_material *m, const char *key)
{
#define F(k)                                                                                       \
    if (!strcmp(key, #k))                                                                          \
        return m->k;
    F(E_b)
    F(nu_b)
    F(sigma_max)
    F(tau_max) F(sigma_yield) F(alpha) F(ratio_sigma_fat) F(ratio_tau_fat) F(delta_n) F(delta_s)
        F(ratio_sigma_cfat) F(delta_c)
#undef F
        return NAN;
}

int uhpc_bond_material_check(const uhpc_bond_material *m, const char *file, const char *where)
{
    const uhpc_bond_law_info *law = uhpc_bond_law_find(m->law);
    if (!law)
        return uhpc_error_set(UHPC_EKEY, "%s: %s.law = \"%s\" is not a known bond law (known: %s)",
                              file, where, m->law, uhpc_bond_law_names());
    const char *key = "?", *why = "?";
    if (law->check(m, &key, &why))
        return uhpc_error_set(UHPC_ERANGE, "%s: bond law \"%s\": key \"%s.%s\" = %g %s", file,
                              law->name, where, key, field_value(m, key), why);
    return 0;
}

int uhpc_bond_params_make(const uhpc_bond_material *m, int break_at_zero_cap, uhpc_bond_params *p)
{
    const uhpc_bond_law_info *law = uhpc_bond_law_find(m->law);
    if (!law)
        return uhpc_error_set(UHPC_EKEY, "unknown bond law \"%s\"", m->law);
    memset(p, 0, sizeof *p);
    p->law = law->id;
    p->break_at_zero_cap = break_at_zero_cap;
    p->E = m->E_b;
    p->G = m->E_b / (2.0 * (1.0 + m->nu_b));
    p->sigma_max = m->sigma_max;
    p->tau_max = m->tau_max;
    int rheo =
        law->id == UHPC_BOND_LAW_RHEOLOGICAL || law->id == UHPC_BOND_LAW_RHEOLOGICAL_COMPRESSION;
    p->sigma_yield = rheo ? m->sigma_yield : INFINITY;
    p->alpha = m->alpha;
    p->sigma_fat = m->ratio_sigma_fat * m->sigma_yield;
    p->tau_fat = m->ratio_tau_fat * m->tau_max;
    if (law->id == UHPC_BOND_LAW_RHEOLOGICAL_COMPRESSION) {
        p->sigma_cfat = m->ratio_sigma_cfat * m->sigma_max;
        p->cfat_factor = 1.0 - pow(10.0, -m->delta_c);
    } else {
        p->sigma_cfat = INFINITY;
        p->cfat_factor = 1.0;
    }
    return 0;
}
