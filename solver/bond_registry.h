/* Registry of bond laws (one header per law in solver/laws/), like curl's protocol list: scene
 * bond materials name their law by string; the registry resolves it to an id and checks the
 * law's parameters. */
#ifndef UHPC_SOLVER_BOND_REGISTRY_H
#define UHPC_SOLVER_BOND_REGISTRY_H

#include "laws/bond_state.h"
#include "uhpc/scene.h"

typedef struct {
    const char *name;
    int id; /* UHPC_BOND_LAW_* */
    const char *description;
    /* 0 = fine; else *key and *why describe the problem (host only) */
    int (*check)(const uhpc_bond_material *m, const char **key, const char **why);
} uhpc_bond_law_info;

extern const uhpc_bond_law_info uhpc_bond_laws[];
extern const int uhpc_bond_nlaws;

/* Look a law up by name; NULL when unknown. */
const uhpc_bond_law_info *uhpc_bond_law_find(const char *name);
/* Resolve and check the material of bond type `type`; `file` and `where` name the source for
 * the message (e.g. "params.json", "bond.binder"). Sets the error and returns -1 when bad. */
int uhpc_bond_material_check(const uhpc_bond_material *m, const char *file, const char *where);
/* Device parameters from a checked material. */
int uhpc_bond_params_make(const uhpc_bond_material *m, int break_at_zero_cap, uhpc_bond_params *p);
/* Comma-separated list of law names (for messages and --help). */
const char *uhpc_bond_law_names(void);

#endif
