/* The pythonfmu front: fmi2DoStep, the status queries and the functions the FMUs do not
 * support (see front.h).
 *
 * Stepping is synchronous (canRunAsynchronuously = false): fmi2DoStep returns when the step
 * is done, so fmi2CancelStep has nothing to cancel.  fmi2DoStep returns fmi2Discard when the
 * slave wants the simulation to stop (its motion left the model's range): then
 * fmi2GetBooleanStatus(fmi2Terminated) is fmi2True and fmi2GetRealStatus(fmi2LastSuccessfulTime)
 * the time reached, both from the channel.  A plain step of the airfoil (the slave has armed
 * the fast path) is taken by the kernel itself, with no Python (front_fast.c).
 */
#include "front.h"
#include "inner.h"

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Shim *s = front_begin(c, FMU_FN_DoStep);
    if (s == NULL || fmu_guard_step(&s->log, currentCommunicationPoint, communicationStepSize))
        return fmi2Error;
    ++s->steps;
    if (front_fast_step(s, currentCommunicationPoint, communicationStepSize) > 0) return fmi2OK;
    front_touch(s, 1);
    return front_post(s, F.DoStep(s->inner, currentCommunicationPoint, communicationStepSize,
                                  noSetFMUStatePriorToCurrentPoint));
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c)
{
    if (!fmu_registry_contains(&front_instances, c)) return fmi2Error;
    fmu_log_error(&((Shim *)c)->log,
                  "fmi2CancelStep: there is no step to cancel: this FMU steps synchronously "
                  "(canRunAsynchronuously = false), fmi2DoStep returns when the step is done");
    return fmi2Error;
}

/* A status kind this FMU does not have: fmi2Discard, as FMI 2.0 prescribes. */
static fmi2Status not_available(Shim *s, FmuFunction fn, fmi2StatusKind kind)
{
    fmu_logf(&s->log, fmi2Discard, "logStatusDiscard",
             "%s: status kind %d is not available: this FMU steps synchronously "
             "(canRunAsynchronuously = false) and has only fmi2Terminated (Boolean) and "
             "fmi2LastSuccessfulTime (Real)",
             fmu_functions[fn].name, (int)kind);
    return fmi2Discard;
}

#define STATUS_BEGIN(Name, value)                                                                \
    Shim *s = front_begin(c, FMU_FN_Get##Name##Status);                                          \
    if (s == NULL || fmu_guard_pointer(&s->log, value, FMU_FN_Get##Name##Status, "value"))      \
        return fmi2Error;

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s_, fmi2Status *value)
{
    STATUS_BEGIN(, value)
    return not_available(s, FMU_FN_GetStatus, s_);
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s_, fmi2Real *value)
{
    STATUS_BEGIN(Real, value)
    if (s_ != fmi2LastSuccessfulTime) return not_available(s, FMU_FN_GetRealStatus, s_);
    *value = s->chan->last_time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s_,
                                            fmi2Integer *value)
{
    STATUS_BEGIN(Integer, value)
    return not_available(s, FMU_FN_GetIntegerStatus, s_);
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s_,
                                            fmi2Boolean *value)
{
    STATUS_BEGIN(Boolean, value)
    if (s_ != fmi2Terminated) return not_available(s, FMU_FN_GetBooleanStatus, s_);
    *value = s->chan->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s_,
                                           fmi2String *value)
{
    STATUS_BEGIN(String, value)
    return not_available(s, FMU_FN_GetStringStatus, s_);
}
#undef STATUS_BEGIN

/* A function the model description says the FMU does not provide. */
static fmi2Status unsupported(fmi2Component c, FmuFunction fn, const char *why)
{
    Shim *s = front_begin(c, fn);
    if (s == NULL) return fmi2Error;
    fmu_log_error(&s->log, "%s is not supported: %s", fmu_functions[fn].name, why);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown,
        (void)dvUnknown;
    return unsupported(c, FMU_FN_GetDirectionalDerivative, "providesDirectionalDerivative = false");
}

/* Input derivatives of order 1 (canInterpolateInputs = true): checked here, then passed to the
 * slave as a fmi2SetReal of the reserved value references SHIM_DERIVATIVE_VR_BASE + vr (the
 * front's fmi2SetReal refuses those from importers: they are no variables). */
#define FRONT_MAX_DERIVATIVES 64
FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                   size_t nvr, const fmi2Integer order[],
                                                   const fmi2Real value[])
{
#if SHIM_CAN_INTERPOLATE_INPUTS
    Shim *s = front_begin(c, FMU_FN_SetRealInputDerivatives);
    if (s == NULL ||
        fmu_guard_input_derivatives(&s->log, &front_variables, vr, nvr, order, value, 1) != 0)
        return fmi2Error;
    if (nvr > FRONT_MAX_DERIVATIVES) {
        fmu_log_error(&s->log, "fmi2SetRealInputDerivatives: %zu derivatives in one call, more than "
                      "the FMU's %d inputs can have", nvr, FRONT_MAX_DERIVATIVES);
        return fmi2Error;
    }
    if (nvr == 0) return fmi2OK;
    fmi2ValueReference mapped[FRONT_MAX_DERIVATIVES];
    for (size_t i = 0; i < nvr; ++i) mapped[i] = SHIM_DERIVATIVE_VR_BASE + vr[i];
    front_touch(s, 1); /* the loads carry the inputs' rates */
    return front_post(s, F.SetReal(s->inner, mapped, nvr, value));
#else
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, FMU_FN_SetRealInputDerivatives,
                       "canInterpolateInputs = false: inputs are held over a communication step");
#endif
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                    size_t nvr, const fmi2Integer order[],
                                                    fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, FMU_FN_GetRealOutputDerivatives, "maxOutputDerivativeOrder = 0");
}
