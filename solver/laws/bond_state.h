/* Per-bond state and per-bond-type parameters (paper Section 5.2, Eqs. 2-12). Plain structs of
 * doubles and ints so that the same arrays live on the host and on the GPU. */
#ifndef UHPC_LAWS_BOND_STATE_H
#define UHPC_LAWS_BOND_STATE_H

#include "hd.h"
#include "uhpc/scene.h" /* uhpc_bond_material (plain struct) for the parameter checks */
#include "vec3.h"
#include <stdint.h>

/* Law ids: index into solver/bond_registry.c. Keep values stable (stored in checkpoints). */
enum {
    UHPC_BOND_LAW_ELASTIC = 0,
    UHPC_BOND_LAW_RHEOLOGICAL = 1,
    UHPC_BOND_LAW_RHEOLOGICAL_COMPRESSION = 2, /* + compression fatigue, not in the paper */
    UHPC_BOND_NLAWS = 3
};

/* uhpc_bond_state.flags; DAMAGED_N / DAMAGED_S record that a tensile / shear fatigue event has
 * happened (the "initial" reading of Eqs. 7 and 10 needs them) */
enum { UHPC_BF_BROKEN = 1, UHPC_BF_YIELDED = 2, UHPC_BF_DAMAGED_N = 4, UHPC_BF_DAMAGED_S = 8 };
/* UHPC_EVENTS_ONCE_PER_CYCLE: the tensile / shear event of this load excursion has been counted;
 * cleared when the stress falls below rearm x the fatigue level */
enum { UHPC_BF_SPENT_N = 16, UHPC_BF_SPENT_S = 32 };

/* Readings of the paper's rheological law where its text admits more than one (docs/model.md,
 * "Readings"). Eq. 4 after the first yield: */
enum {
    UHPC_SOFTEN_CAP = 0,           /* the cap falls by alpha E_b d_eps while loading beyond it;
                                      unloading and reloading below the cap are elastic */
    UHPC_SOFTEN_PERSISTENT = 1,    /* once yielded, every tensile increment of a bond in tension
                                      follows -alpha E_b: cycles ratchet the stress down */
    UHPC_SOFTEN_PLASTIC_STRAIN = 2 /* a plastic strain carries the softening: the cap is
                                      sigma_yield - alpha E_b eps_p, the stress is E_b (eps -
                                      eps_p) (the form of MUSEN's plastic concrete bond) */
};
/* What a diameter reduction (Eqs. 7, 10) does to the stored state: */
enum {
    UHPC_SHRINK_KEEP_STRESS = 0, /* sigma, tau kept; moments scaled by f^4 (same curvature) */
    UHPC_SHRINK_KEEP_FORCE = 1,  /* forces and moments kept: sigma, tau rise by 1/f^2, the
                                    bending and torsion fibre stresses by 1/f^3 (a code that
                                    stores forces) */
    UHPC_SHRINK_KEEP_MOMENT = 2  /* sigma, tau kept, moments kept: the fibre stresses rise by
                                    1/f^3 (MUSEN's elastic solid bond: normal and tangential
                                    force from strain times the cross-cut, moments stored) */
};
/* Which down-crossings of the fatigue levels are events (Eqs. 5-6, 8-9): */
enum {
    UHPC_EVENTS_EVERY_CROSSING = 0, /* as printed: every step whose previous stress was above the
                                       level and whose current stress is below it */
    UHPC_EVENTS_ONCE_PER_CYCLE = 1  /* not in the paper: a crossing counts only once until the
                                       stress has fallen below rearm x the level, so vibration
                                       around the level within one load excursion is one event */
};
/* Which diameter Eqs. 7 and 10 multiply: */
enum {
    UHPC_DAMAGE_CURRENT = 0, /* d <- d (1 - 10^-delta): events compound */
    UHPC_DAMAGE_INITIAL = 1  /* d <- d_init (1 - 10^-delta) as printed: one reduction per mode */
};
/* uhpc_bond_state.break_mode: why a bond was removed */
enum {
    UHPC_BREAK_NONE = 0,
    UHPC_BREAK_SHEAR = 1,   /* Eq. 11: shear + torsion above tau_max */
    UHPC_BREAK_NORMAL = 2,  /* Eq. 12: normal + bending above sigma_max */
    UHPC_BREAK_SOFTENED = 3 /* tension cap of the softening branch (Eq. 4) reached zero */
};
/* event bits returned by a law's step function */
enum {
    UHPC_EV_FATIGUE_N = 1, /* Eqs. 5-7 fired this step */
    UHPC_EV_FATIGUE_S = 2, /* Eqs. 8-10 fired this step */
    UHPC_EV_BROKE = 4,
    UHPC_EV_YIELD = 8,     /* first time on the softening branch */
    UHPC_EV_FATIGUE_C = 16 /* compression fatigue event (rheological_compression, not in the
                              paper; counted in n_fat_n) */
};

typedef struct {
    double sigma;  /* normal stress, tension positive [Pa] (Eqs. 2-4) */
    double tau[3]; /* shear stress vector acting on particle j [Pa] */
    double Mt;     /* torsion moment about the axis n, acting on j [N m] */
    double Mb[3];  /* bending moment vector acting on j [N m] */
    double d;      /* current diameter [m] (Eqs. 7, 10 shrink it) */
    double cap;    /* current tensile cap: sigma_yield initially, lowered by softening (Eq. 4) */
    double sigma_prev;  /* sigma of the previous step (Eqs. 5-6), written by the step function */
    double tau_prev;    /* |tau| of the previous step (Eqs. 8-9) */
    int32_t flags;      /* UHPC_BF_* */
    int32_t break_mode; /* UHPC_BREAK_* */
    int32_t n_fat_n;    /* number of normal-direction fatigue events so far: tensile (Eq. 7)
                           and, for rheological_compression, compressive ones */
    int32_t n_fat_s;    /* number of shear fatigue events (Eq. 10) so far */
} uhpc_bond_state;

/* Device-friendly copy of uhpc_bond_material (include/uhpc/scene.h) with the law resolved to an
 * id and the fatigue levels precomputed. Per-bond delta_n / delta_s come from the scene arrays. */
typedef struct {
    int law;               /* UHPC_BOND_LAW_* */
    int break_at_zero_cap; /* 1: a bond whose softening cap reaches 0 is broken
                              (docs/model.md) */
    int softening;         /* UHPC_SOFTEN_* (Eq. 4 reading) */
    int shrink;            /* UHPC_SHRINK_* (stored state after Eqs. 7, 10) */
    int damage_base;       /* UHPC_DAMAGE_* (diameter that Eqs. 7, 10 multiply) */
    int events;            /* UHPC_EVENTS_* (which crossings of Eqs. 5-6, 8-9 count) */
    double rearm;          /* UHPC_EVENTS_ONCE_PER_CYCLE: re-arm below rearm x the level */
    double E;              /* E_b [Pa] */
    double G;              /* G_b = E_b / (2 (1 + nu_b)) [Pa] */
    double sigma_max;      /* Eq. 12 [Pa] */
    double tau_max;        /* Eq. 11 [Pa] */
    double sigma_yield;    /* sigma_ten,yield [Pa] */
    double alpha;          /* Eq. 4 */
    double sigma_fat;      /* sigma_ten,fatigue = ratio_sigma_fat * sigma_yield [Pa] */
    double tau_fat;        /* tau_s,fatigue = ratio_tau_fat * tau_max [Pa] */
    double sigma_cfat;     /* compressive fatigue level ratio_sigma_cfat * sigma_max [Pa]
                              (rheological_compression only; INFINITY otherwise) */
    double cfat_factor;    /* diameter factor of a compressive event, 1 - 10^-delta_c */
} uhpc_bond_params;

/* Kinematic increments of one step, computed once for every law (laws/bond_common.h). */
typedef struct {
    uhpc_v3 n;      /* current unit axis i -> j */
    double dist;    /* current centre distance [m] */
    double ri, rj;  /* lever arms from the centres to the bond's contact plane [m] */
    double deps_n;  /* Eq. 2: v_rel,n dt / L_init (positive when the particles separate) */
    uhpc_v3 dgam;   /* tangential analogue: v_rel,t dt / L_init (relative motion of j's side) */
    double dkap_n;  /* twist increment: w_rel,n dt / L_init [1/m * m = rad/m * m] */
    uhpc_v3 dkap_t; /* bending increment: w_rel,t dt / L_init */
} uhpc_bond_kin;

UHPC_HD void uhpc_bond_state_init(uhpc_bond_state *s, double d_init, double sigma_yield)
{
    s->sigma = 0;
    s->tau[0] = s->tau[1] = s->tau[2] = 0;
    s->Mt = 0;
    s->Mb[0] = s->Mb[1] = s->Mb[2] = 0;
    s->d = d_init;
    s->cap = sigma_yield;
    s->sigma_prev = 0;
    s->tau_prev = 0;
    s->flags = 0;
    s->break_mode = UHPC_BREAK_NONE;
    s->n_fat_n = 0;
    s->n_fat_s = 0;
}

/* Cross-section properties of the cylindrical bond at its current diameter. */
UHPC_HD double uhpc_bond_area(double d)
{
    return 0.25 * UHPC_PI * d * d;
}
UHPC_HD double uhpc_bond_I(double d) /* bending second moment pi d^4 / 64 (J_b in Eq. 12) */
{
    return UHPC_PI * d * d * d * d / 64.0;
}
UHPC_HD double uhpc_bond_J(double d) /* polar second moment pi d^4 / 32 (I_T,b in Eq. 11) */
{
    return UHPC_PI * d * d * d * d / 32.0;
}

/* Scale the diameter by f (Eqs. 7 and 10). KEEP_STRESS: the stress state (sigma, tau) is kept,
 * the moments are scaled by f^4 so that the bond keeps its curvature (M = E I kappa, I ~ d^4);
 * the carried force falls by f^2. KEEP_FORCE: force (sigma A, tau A) and moments are kept, so
 * sigma and tau rise by 1/f^2 and the fibre stresses M d / (2 I) by 1/f^3. KEEP_MOMENT: sigma,
 * tau and the moments are kept (the fibre stresses rise by 1/f^3). */
UHPC_HD void uhpc_bond_shrink(uhpc_bond_state *s, double f, int mode)
{
    s->d *= f;
    if (mode == UHPC_SHRINK_KEEP_MOMENT)
        return;
    if (mode == UHPC_SHRINK_KEEP_FORCE) {
        double g = 1.0 / (f * f);
        s->sigma *= g;
        s->tau[0] *= g;
        s->tau[1] *= g;
        s->tau[2] *= g;
        return;
    }
    double f4 = f * f * f * f;
    s->Mt *= f4;
    s->Mb[0] *= f4;
    s->Mb[1] *= f4;
    s->Mb[2] *= f4;
}

/* One fatigue event of mode `flag` (UHPC_BF_DAMAGED_N: Eq. 7 with delta_n, _S: Eq. 10 with
 * delta_s). CURRENT: d <- d (1 - 10^-delta). INITIAL: d <- d_init (1 - 10^-delta), read as "the
 * diameter becomes that value": the bond's diameter relative to d_init is the smallest factor of
 * the modes that already fired, so a repeated event of the same mode changes nothing. */
UHPC_HD void uhpc_bond_fatigue_shrink(const uhpc_bond_params *p, double delta_n, double delta_s,
                                      int flag, uhpc_bond_state *s)
{
    double fn = 1.0 - pow(10.0, -delta_n), fs = 1.0 - pow(10.0, -delta_s);
    double f = flag == UHPC_BF_DAMAGED_N ? fn : fs;
    if (p->damage_base == UHPC_DAMAGE_INITIAL) {
        double now = 1.0;
        if (s->flags & UHPC_BF_DAMAGED_N)
            now = fmin(now, fn);
        if (s->flags & UHPC_BF_DAMAGED_S)
            now = fmin(now, fs);
        f = fmin(now, f) / now;
    }
    s->flags |= flag;
    if (f < 1.0)
        uhpc_bond_shrink(s, f, p->shrink);
}

/* Breakage checks with the current diameter. Eq. 11: |tau| + |M_t| d / (2 J) > tau_max;
 * Eq. 12: sigma + |M_b| d / (2 I) > sigma_max (sigma signed: compression never breaks a bond,
 * Section 5.3). Returns UHPC_BREAK_* (0 = intact). */
UHPC_HD int uhpc_bond_break_check(const uhpc_bond_params *p, const uhpc_bond_state *s)
{
    double d = s->d;
    double tau = sqrt(s->tau[0] * s->tau[0] + s->tau[1] * s->tau[1] + s->tau[2] * s->tau[2]);
    double mb = sqrt(s->Mb[0] * s->Mb[0] + s->Mb[1] * s->Mb[1] + s->Mb[2] * s->Mb[2]);
    if (tau + fabs(s->Mt) * d / (2.0 * uhpc_bond_J(d)) > p->tau_max)
        return UHPC_BREAK_SHEAR;
    if (s->sigma + mb * d / (2.0 * uhpc_bond_I(d)) > p->sigma_max)
        return UHPC_BREAK_NORMAL;
    return UHPC_BREAK_NONE;
}

#endif
