/* The pythonfmu front: the instance registry, the channel and the status of a forwarded call
 * (see front.h). */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "front.h"
#include "inner.h"

static const FmuVariable variables[] = SHIM_VARIABLES; /* sorted by (vr, type) */
const FmuVariableTable front_variables = {variables, sizeof variables / sizeof variables[0]};
const char *const front_log_categories[] = SHIM_LOG_CATEGORIES;
const size_t front_n_log_categories =
    sizeof front_log_categories / sizeof front_log_categories[0];
FmuRegistry front_instances = FMU_REGISTRY_INIT;
FmuRegistry front_states = FMU_REGISTRY_INIT;

_Static_assert(sizeof variables / sizeof variables[0] <= SHIM_CHANNEL_SLOTS,
               "more variables than channel slots");

Shim *front_begin(fmi2Component c, FmuFunction fn)
{
    /* an instance this library never handed out, or one freed already: nothing to log to */
    if (!fmu_registry_contains(&front_instances, c)) return NULL;
    Shim *s = c;
    if (s->dead) {
        fmu_log_error(&s->log,
                      "%s: the instance failed with fmi2Fatal earlier; only fmi2FreeInstance may "
                      "be called",
                      fmu_functions[fn].name);
        return NULL;
    }
    if (fmu_guard_phase(&s->log, s->chan->phase, fn) != 0) return NULL;
    return s;
}

fmi2Status front_post(Shim *s, fmi2Status st)
{
    if (st >= fmi2Fatal) s->dead = 1;
    if (st >= fmi2Error) return st;
    int32_t recorded = s->chan->status;
    s->chan->status = 0;
    if (recorded <= (int32_t)st || recorded > (int32_t)fmi2Error) return st;
    return (fmi2Status)recorded;
}

void front_touch(Shim *s, int outputs_only)
{
    Channel *ch = s->chan;
    ch->fast_kernel = 0; /* the call may change the run: the slave arms the fast path again */
    if (!outputs_only) {
        memset(ch->valid, 0, sizeof ch->valid);
        return;
    }
    for (size_t k = 0; k < front_variables.n; ++k)
        if (variables[k].causality == FMU_OUTPUT) ch->valid[variables[k].slot] = 0;
}

void front_touch_set(Shim *s, const fmi2ValueReference vr[], size_t nvr, FmuType type)
{
    for (size_t i = 0; i < nvr; ++i) {
        const FmuVariable *v = fmu_variable(&front_variables, vr[i], type);
        if (v == NULL || v->causality != FMU_INPUT) {
            front_touch(s, 0);
            return;
        }
    }
    front_touch(s, 1); /* inputs: the outputs follow them, nothing else does */
    for (size_t i = 0; i < nvr; ++i) s->chan->valid[fmu_variable(&front_variables, vr[i], type)->slot] = 0;
}

int front_attach_channel(Shim *s)
{
    if (s->chan == NULL) s->chan = malloc(sizeof(Channel));
    if (s->chan == NULL) return -1;
    memset(s->chan, 0, sizeof(Channel));
    char address[32];
    snprintf(address, sizeof address, "%" PRIuPTR, (uintptr_t)s->chan);
    const fmi2ValueReference vr = SHIM_CHANNEL_VR;
    fmi2String value = address;
    fmi2Status st = F.SetString(s->inner, &vr, 1, &value);
    if (st >= fmi2Fatal) s->dead = 1;
    s->chan->status = 0;
    s->chan->info = fmu_log_wants(&s->log, fmi2OK, "logInfo");
    return st <= fmi2Warning && s->chan->magic == SHIM_CHANNEL_MAGIC ? 0 : -1;
}

int front_serve(const Shim *s, const fmi2ValueReference vr[], size_t nvr, FmuType type,
                void *values)
{
    const Channel *ch = s->chan;
    for (size_t i = 0; i < nvr; ++i) {
        const FmuVariable *v = fmu_variable(&front_variables, vr[i], type);
        if (v == NULL || !ch->valid[v->slot]) return 0;
        double x = ch->value[v->slot];
        switch (type) {
        case FMU_REAL: ((fmi2Real *)values)[i] = x; break;
        case FMU_INTEGER: ((fmi2Integer *)values)[i] = (fmi2Integer)x; break;
        case FMU_BOOLEAN: ((fmi2Boolean *)values)[i] = x != 0.0 ? fmi2True : fmi2False; break;
        default: return 0;
        }
    }
    return 1;
}

void front_inner_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    (void)instance; /* pythonfmu's copy of the name the front gave it */
    const Shim *s = env;
    if (s == NULL) return;
    const char *cat = category != NULL && category[0] ? category : fmu_log_status_category(status);
    fmu_log_text(&s->log, status, cat, message);
}
