/* Argument and call-sequence guards of an FMI 2.0 co-simulation FMU.
 *
 * Free of any model and of Python: the pythonfmu front and a native C FMU link it unchanged.
 * Each guard returns 0 if the call may go on, else logs why (fmi2Error, through fmu_log) and
 * returns -1; the caller then returns fmi2Error without changing anything, so the instance
 * stays usable ("the call had no effect").
 *
 * The phases are FMI 2.0's co-simulation states (section 4.2.4) that a synchronous slave can
 * be in.  FMU_STEP_FAILED is "stepFailed" (fmi2DoStep returned fmi2Discard: the slave wants to
 * stop, see fmi2GetBooleanStatus(fmi2Terminated)); FMU_ERROR is "error" (a call returned
 * fmi2Error and left the model unusable, e.g. a doStep that failed half-way).  The allowed
 * phases of each function (fmu_functions[]) are FMI 2.0's table, with two additions that cost
 * a careless host nothing: fmi2Terminate is also accepted before and in initialization mode and
 * in the error phase (a host that gives up and terminates, then frees, gets no second error),
 * and the fmi2Get*Status functions in the error phase.
 */
#ifndef FMU_GUARD_H
#define FMU_GUARD_H

#include <stddef.h>

#include "fmi2Functions.h"
#include "fmu_log.h"

typedef enum {
    FMU_INSTANTIATED = 1 << 0,
    FMU_INITIALIZATION = 1 << 1,
    FMU_STEP_COMPLETE = 1 << 2,
    FMU_STEP_FAILED = 1 << 3,
    FMU_TERMINATED = 1 << 4,
    FMU_ERROR = 1 << 5,
} FmuPhase;

#define FMU_ANY_PHASE                                                                            \
    (FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_STEP_COMPLETE | FMU_STEP_FAILED |             \
     FMU_TERMINATED | FMU_ERROR)

/* "instantiated", "initialization", "step", "failed", "terminated", "error" (or "unknown"). */
const char *fmu_phase_name(int phase);

/* The co-simulation functions that take an instance, in the order of fmu_functions[]. */
typedef enum {
    FMU_FN_SetDebugLogging,
    FMU_FN_FreeInstance,
    FMU_FN_SetupExperiment,
    FMU_FN_EnterInitializationMode,
    FMU_FN_ExitInitializationMode,
    FMU_FN_Terminate,
    FMU_FN_Reset,
    FMU_FN_GetReal,
    FMU_FN_GetInteger,
    FMU_FN_GetBoolean,
    FMU_FN_GetString,
    FMU_FN_SetReal,
    FMU_FN_SetInteger,
    FMU_FN_SetBoolean,
    FMU_FN_SetString,
    FMU_FN_GetFMUstate,
    FMU_FN_SetFMUstate,
    FMU_FN_FreeFMUstate,
    FMU_FN_SerializedFMUstateSize,
    FMU_FN_SerializeFMUstate,
    FMU_FN_DeSerializeFMUstate,
    FMU_FN_GetDirectionalDerivative,
    FMU_FN_SetRealInputDerivatives,
    FMU_FN_GetRealOutputDerivatives,
    FMU_FN_DoStep,
    FMU_FN_CancelStep,
    FMU_FN_GetStatus,
    FMU_FN_GetRealStatus,
    FMU_FN_GetIntegerStatus,
    FMU_FN_GetBooleanStatus,
    FMU_FN_GetStringStatus,
    FMU_FN_COUNT
} FmuFunction;

typedef struct {
    const char *name; /* "fmi2DoStep" */
    int allowed;      /* FmuPhase bits */
} FmuFunctionInfo;

extern const FmuFunctionInfo fmu_functions[FMU_FN_COUNT];

/* The call sequence: ``fn`` in ``phase``. */
int fmu_guard_phase(const FmuLog *lg, int phase, FmuFunction fn);

/* A pointer argument that must not be NULL. */
int fmu_guard_pointer(const FmuLog *lg, const void *p, FmuFunction fn, const char *argument);

/* An array argument of n elements (NULL is allowed for n = 0 only). */
int fmu_guard_array(const FmuLog *lg, const void *p, size_t n, FmuFunction fn,
                    const char *argument);

/* fmi2DoStep's currentCommunicationPoint (finite) and communicationStepSize (> 0, finite). */
int fmu_guard_step(const FmuLog *lg, fmi2Real current, fmi2Real step);

/* ---- the model description's variables ------------------------------------------------ */

typedef enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN, FMU_STRING } FmuType;
typedef enum {
    FMU_PARAMETER,
    FMU_CALCULATED_PARAMETER,
    FMU_INPUT,
    FMU_OUTPUT,
    FMU_LOCAL,
    FMU_INDEPENDENT
} FmuCausality;

typedef struct {
    fmi2ValueReference vr;
    FmuType type;
    FmuCausality causality;
    int slot;         /* the variable's index in ModelVariables (0-based) */
    const char *name;
} FmuVariable;

/* The variables, sorted by (vr, type). */
typedef struct {
    const FmuVariable *v;
    size_t n;
} FmuVariableTable;

/* "Real", "Integer", "Boolean", "String". */
const char *fmu_type_name(FmuType type);

/* The variable of value reference vr and this type, or NULL. */
const FmuVariable *fmu_variable(const FmuVariableTable *t, fmi2ValueReference vr, FmuType type);

/* fmi2Get<type> / fmi2Set<type> of nvr variables: vr and values not NULL (for nvr > 0), every vr
 * a variable of the type, and for a set every variable a parameter or an input. */
int fmu_guard_variables(const FmuLog *lg, const FmuVariableTable *t, FmuFunction fn,
                        const fmi2ValueReference vr[], size_t nvr, const void *values,
                        FmuType type, int set);

/* fmi2SetRealInputDerivatives of nvr inputs: vr, order and value not NULL (for nvr > 0), every vr
 * a Real input, every order at least 1 and at most max_order, every value finite. */
int fmu_guard_input_derivatives(const FmuLog *lg, const FmuVariableTable *t,
                                const fmi2ValueReference vr[], size_t nvr,
                                const fmi2Integer order[], const fmi2Real value[], int max_order);

#endif