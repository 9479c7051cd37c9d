/* Argument and call-sequence guards of an FMI 2.0 co-simulation FMU (see fmu_guard.h). */
#include "fmu_guard.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define I FMU_INSTANTIATED
#define N FMU_INITIALIZATION
#define C FMU_STEP_COMPLETE
#define F FMU_STEP_FAILED
#define T FMU_TERMINATED
#define E FMU_ERROR

/* FMI 2.0 section 4.2.4, with fmi2Terminate also in I, N and E, and the status queries in E. */
const FmuFunctionInfo fmu_functions[FMU_FN_COUNT] = {
    [FMU_FN_SetDebugLogging] = {"fmi2SetDebugLogging", FMU_ANY_PHASE},
    [FMU_FN_FreeInstance] = {"fmi2FreeInstance", FMU_ANY_PHASE},
    [FMU_FN_SetupExperiment] = {"fmi2SetupExperiment", I},
    [FMU_FN_EnterInitializationMode] = {"fmi2EnterInitializationMode", I},
    [FMU_FN_ExitInitializationMode] = {"fmi2ExitInitializationMode", N},
    [FMU_FN_Terminate] = {"fmi2Terminate", I | N | C | F | E},
    [FMU_FN_Reset] = {"fmi2Reset", FMU_ANY_PHASE},
    [FMU_FN_GetReal] = {"fmi2GetReal", N | C | F | T | E},
    [FMU_FN_GetInteger] = {"fmi2GetInteger", N | C | F | T | E},
    [FMU_FN_GetBoolean] = {"fmi2GetBoolean", N | C | F | T | E},
    [FMU_FN_GetString] = {"fmi2GetString", N | C | F | T | E},
    [FMU_FN_SetReal] = {"fmi2SetReal", I | N | C},
    [FMU_FN_SetInteger] = {"fmi2SetInteger", I | N | C},
    [FMU_FN_SetBoolean] = {"fmi2SetBoolean", I | N | C},
    [FMU_FN_SetString] = {"fmi2SetString", I | N | C},
    [FMU_FN_GetFMUstate] = {"fmi2GetFMUstate", FMU_ANY_PHASE},
    [FMU_FN_SetFMUstate] = {"fmi2SetFMUstate", FMU_ANY_PHASE},
    [FMU_FN_FreeFMUstate] = {"fmi2FreeFMUstate", FMU_ANY_PHASE},
    [FMU_FN_SerializedFMUstateSize] = {"fmi2SerializedFMUstateSize", FMU_ANY_PHASE},
    [FMU_FN_SerializeFMUstate] = {"fmi2SerializeFMUstate", FMU_ANY_PHASE},
    [FMU_FN_DeSerializeFMUstate] = {"fmi2DeSerializeFMUstate", FMU_ANY_PHASE},
    [FMU_FN_GetDirectionalDerivative] = {"fmi2GetDirectionalDerivative", N | C | F | T},
    [FMU_FN_SetRealInputDerivatives] = {"fmi2SetRealInputDerivatives", I | N | C},
    [FMU_FN_GetRealOutputDerivatives] = {"fmi2GetRealOutputDerivatives", C | F | T},
    [FMU_FN_DoStep] = {"fmi2DoStep", C},
    [FMU_FN_CancelStep] = {"fmi2CancelStep", 0}, /* only while an asynchronous step is pending */
    [FMU_FN_GetStatus] = {"fmi2GetStatus", C | F | T | E},
    [FMU_FN_GetRealStatus] = {"fmi2GetRealStatus", C | F | T | E},
    [FMU_FN_GetIntegerStatus] = {"fmi2GetIntegerStatus", C | F | T | E},
    [FMU_FN_GetBooleanStatus] = {"fmi2GetBooleanStatus", C | F | T | E},
    [FMU_FN_GetStringStatus] = {"fmi2GetStringStatus", C | F | T | E},
};

static const char *const phase_names[] = {"instantiated", "initialization", "step",
                                          "failed",       "terminated",     "error"};

const char *fmu_phase_name(int phase)
{
    for (int k = 0; k < 6; ++k)
        if (phase == 1 << k) return phase_names[k];
    return "unknown";
}

static const char *hint(int phase, int allowed)
{
    if (phase & (F | E))
        return " (restore an earlier state with fmi2SetFMUstate, or call fmi2Reset)";
    if ((phase & (I | N)) && (allowed & C) && !(allowed & phase))
        return " (after fmi2ExitInitializationMode)";
    return "";
}

int fmu_guard_phase(const FmuLog *lg, int phase, FmuFunction fn)
{
    const FmuFunctionInfo *f = &fmu_functions[fn];
    if (f->allowed & phase) return 0;
    char allowed[160] = "";
    for (int k = 0; k < 6; ++k) {
        if (!(f->allowed & (1 << k))) continue;
        size_t used = strlen(allowed);
        snprintf(allowed + used, sizeof allowed - used, "%s%s", used ? ", " : "", phase_names[k]);
    }
    fmu_log_error(lg, "%s called in the %s phase; FMI 2.0 allows it in the phases: %s%s", f->name,
                  fmu_phase_name(phase), allowed[0] ? allowed : "none of this FMU",
                  hint(phase, f->allowed));
    return -1;
}

int fmu_guard_pointer(const FmuLog *lg, const void *p, FmuFunction fn, const char *argument)
{
    if (p != NULL) return 0;
    fmu_log_error(lg, "%s: the argument %s is NULL", fmu_functions[fn].name, argument);
    return -1;
}

int fmu_guard_array(const FmuLog *lg, const void *p, size_t n, FmuFunction fn,
                    const char *argument)
{
    if (p != NULL || n == 0) return 0;
    fmu_log_error(lg, "%s: the array %s is NULL but has %zu elements", fmu_functions[fn].name,
                  argument, n);
    return -1;
}

int fmu_guard_step(const FmuLog *lg, fmi2Real current, fmi2Real step)
{
    if (!isfinite(current)) {
        fmu_log_error(lg, "fmi2DoStep: the communication point must be finite, got %g", current);
        return -1;
    }
    if (!(isfinite(step) && step > 0.0)) {
        fmu_log_error(lg,
                      "fmi2DoStep: the communication step size must be positive and finite, got %g",
                      step);
        return -1;
    }
    return 0;
}

const char *fmu_type_name(FmuType type)
{
    static const char *const names[] = {"Real", "Integer", "Boolean", "String"};
    return (unsigned)type < 4 ? names[type] : "?";
}

static int compare(const FmuVariable *v, fmi2ValueReference vr, FmuType type)
{
    if (v->vr != vr) return v->vr < vr ? -1 : 1;
    if (v->type != type) return v->type < type ? -1 : 1;
    return 0;
}

const FmuVariable *fmu_variable(const FmuVariableTable *t, fmi2ValueReference vr, FmuType type)
{
    size_t lo = 0, hi = t->n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        int c = compare(&t->v[mid], vr, type);
        if (c == 0) return &t->v[mid];
        if (c < 0) lo = mid + 1;
        else hi = mid;
    }
    return NULL;
}

static const char *causality_phrase(FmuCausality c)
{
    switch (c) {
    case FMU_CALCULATED_PARAMETER: return "a calculated parameter";
    case FMU_OUTPUT: return "an output";
    case FMU_LOCAL: return "a local variable";
    case FMU_INDEPENDENT: return "the independent variable";
    default: return "settable";
    }
}

int fmu_guard_variables(const FmuLog *lg, const FmuVariableTable *t, FmuFunction fn,
                        const fmi2ValueReference vr[], size_t nvr, const void *values,
                        FmuType type, int set)
{
    if (fmu_guard_array(lg, vr, nvr, fn, "vr") || fmu_guard_array(lg, values, nvr, fn, "value"))
        return -1;
    const char *name = fmu_functions[fn].name;
    for (size_t i = 0; i < nvr; ++i) {
        const FmuVariable *v = fmu_variable(t, vr[i], type);
        if (v == NULL) {
            fmu_log_error(lg, "%s: no variable has value reference %u (of type %s)", name, vr[i],
                          fmu_type_name(type));
            return -1;
        }
        if (set && v->causality != FMU_PARAMETER && v->causality != FMU_INPUT) {
            fmu_log_error(lg, "%s: %s is %s and cannot be set", name, v->name,
                          causality_phrase(v->causality));
            return -1;
        }
    }
    return 0;
}

int fmu_guard_input_derivatives(const FmuLog *lg, const FmuVariableTable *t,
                                const fmi2ValueReference vr[], size_t nvr,
                                const fmi2Integer order[], const fmi2Real value[], int max_order)
{
    const FmuFunction fn = FMU_FN_SetRealInputDerivatives;
    if (fmu_guard_array(lg, vr, nvr, fn, "vr") || fmu_guard_array(lg, order, nvr, fn, "order") ||
        fmu_guard_array(lg, value, nvr, fn, "value"))
        return -1;
    const char *name = fmu_functions[fn].name;
    for (size_t i = 0; i < nvr; ++i) {
        const FmuVariable *v = fmu_variable(t, vr[i], FMU_REAL);
        if (v == NULL) {
            fmu_log_error(lg, "%s: no variable has value reference %u (of type Real)", name, vr[i]);
            return -1;
        }
        if (v->causality != FMU_INPUT) {
            fmu_log_error(lg, "%s: %s is not an input: derivatives are set of inputs only", name,
                          v->name);
            return -1;
        }
        if (order[i] < 1 || order[i] > max_order) {
            fmu_log_error(lg, "%s: order %d of %s is not valid: this FMU takes derivatives of order 1 "
                          "to %d", name, (int)order[i], v->name, max_order);
            return -1;
        }
        if (!isfinite(value[i])) {
            fmu_log_error(lg, "%s: the derivative of %s must be finite, got %g", name, v->name,
                          value[i]);
            return -1;
        }
    }
    return 0;
}
