/* Pack settings files for the small random specimens (model/specimen.c): the --pack option of
 * calibrate, damage-map fit and loop. JSON keys: generator ("random-network"), dims_mm [X, Y, Z],
 * diameter_mm, bond_cutoff, aggregate_fraction, uhpc_aggregate_fraction (the aggregate fraction
 * used for material "uhpc" where a command builds both materials), grain_radius_mm, seeds. */
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

typedef struct {
    double diameter_mm, bond_cutoff, aggregate_fraction, uhpc_aggregate_fraction, grain_radius_mm;
    char generator[32];
} packcfg;

#define PF(f) offsetof(packcfg, f)
#define PF_SZ(f) UHPC_CFG_SIZE(packcfg, f)
static const uhpc_cfg_field pack_fields[] = {
    {"generator", UHPC_CFG_STRING, 0, 0, 0, 0, PF(generator), "", "\"random-network\"",
     PF_SZ(generator)},
    {"dims_mm", UHPC_CFG_ARRAY, 0, 0, 0, 0, 0, "mm", "prism X, Y, Z"},
    {"diameter_mm", UHPC_CFG_DOUBLE, 0, 0, 100, 1, PF(diameter_mm), "mm", "particle diameter"},
    {"bond_cutoff", UHPC_CFG_DOUBLE, 0, 1, 2, 0, PF(bond_cutoff), "", "bond search / diameter"},
    {"aggregate_fraction", UHPC_CFG_DOUBLE, 0, 0, 0.9, 0, PF(aggregate_fraction), "", ""},
    {"uhpc_aggregate_fraction", UHPC_CFG_DOUBLE, 0, 0, 0.9, 0, PF(uhpc_aggregate_fraction), "", ""},
    {"grain_radius_mm", UHPC_CFG_DOUBLE, 0, 0, 100, 1, PF(grain_radius_mm), "mm", ""},
    {"seeds", UHPC_CFG_ARRAY, 1, 0, 0, 0, 0, "", "one specimen per seed"},
};
#undef PF
#undef PF_SZ

const uhpc_cfg_table *uhpc_packfile_cfg_tables(size_t *n)
{
    static const uhpc_cfg_table t[] = {
        {"pack file", pack_fields, sizeof pack_fields / sizeof pack_fields[0], sizeof(packcfg)},
    };
    *n = sizeof t / sizeof t[0];
    return t;
}

void uhpc_packfile_default(uhpc_packfile *pf)
{
    memset(pf, 0, sizeof *pf);
    uhpc_specimen_spec_default(&pf->spec);
    pf->uhpc_aggregate_fraction = 0.35;
    pf->nseeds = 2;
    pf->seeds[0] = 1;
    pf->seeds[1] = 2;
}

int uhpc_packfile_load(const char *path, uhpc_packfile *pf)
{
    uhpc_packfile_default(pf);
    json_t *root;
    if (uhpc_cfg_load(path, &root))
        return -1;
    uhpc_specimen_spec *sp = &pf->spec;
    packcfg pc = {sp->diameter * 1e3, sp->bond_cutoff, sp->aggregate_fraction,
                  pf->uhpc_aggregate_fraction, sp->grain_radius * 1e3};
    int rc = -1;
    if (uhpc_cfg_apply(root, path, "", pack_fields, sizeof pack_fields / sizeof pack_fields[0],
                       &pc))
        goto out;
    json_t *g = json_object_get(root, "generator");
    if (g && (!json_is_string(g) || strcmp(json_string_value(g), "random-network"))) {
        uhpc_error_set(UHPC_ERANGE,
                       "%s: key \"generator\": only \"random-network\" (model/specimen.c) is "
                       "available in this build",
                       path);
        goto out;
    }
    json_t *d = json_object_get(root, "dims_mm");
    if (d) {
        if (json_array_size(d) != 3) {
            uhpc_error_set(UHPC_EKEY, "%s: key \"dims_mm\" must be [X, Y, Z]", path);
            goto out;
        }
        for (int k = 0; k < 3; k++) {
            json_t *v = json_array_get(d, k);
            if (!json_is_number(v) || !(json_number_value(v) > 0)) {
                uhpc_error_set(UHPC_ERANGE, "%s: key \"dims_mm[%d]\" must be a number > 0", path,
                               k);
                goto out;
            }
            sp->dims[k] = json_number_value(v) * 1e-3;
        }
    }
    json_t *seeds = json_object_get(root, "seeds");
    size_t ns = json_array_size(seeds);
    if (ns < 1 || ns > UHPC_PACK_MAXSEEDS) {
        uhpc_error_set(UHPC_ERANGE, "%s: key \"seeds\" must list 1..%d seeds", path,
                       UHPC_PACK_MAXSEEDS);
        goto out;
    }
    for (size_t k = 0; k < ns; k++) {
        json_t *v = json_array_get(seeds, k);
        if (!json_is_integer(v) || json_integer_value(v) < 0) {
            uhpc_error_set(UHPC_EKEY, "%s: key \"seeds[%zu]\" must be an integer >= 0", path, k);
            goto out;
        }
        pf->seeds[k] = (uint64_t)json_integer_value(v);
    }
    pf->nseeds = (int)ns;
    sp->diameter = pc.diameter_mm * 1e-3;
    sp->bond_cutoff = pc.bond_cutoff;
    sp->aggregate_fraction = pc.aggregate_fraction;
    sp->grain_radius = pc.grain_radius_mm * 1e-3;
    pf->uhpc_aggregate_fraction = pc.uhpc_aggregate_fraction;
    rc = 0;
out:
    json_decref(root);
    return rc;
}

int uhpc_packfile_scenes(const uhpc_packfile *pf, double aggregate_fraction, uhpc_scene *out,
                         int max)
{
    if (pf->nseeds > max)
        return uhpc_error_set(UHPC_ERANGE, "pack: %d seeds, at most %d here", pf->nseeds, max);
    uhpc_specimen_spec sp = pf->spec;
    sp.aggregate_fraction = aggregate_fraction;
    for (int k = 0; k < pf->nseeds; k++) {
        sp.seed = pf->seeds[k];
        if (uhpc_specimen_make(&sp, &out[k])) {
            for (int q = 0; q < k; q++)
                uhpc_scene_free(&out[q]);
            return -1;
        }
    }
    return 0;
}
