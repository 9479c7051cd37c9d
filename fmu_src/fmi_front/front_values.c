/* The pythonfmu front: fmi2Get* and fmi2Set* (see front.h).
 *
 * Every call is checked first (the call sequence, NULL arrays with nvr > 0, every value
 * reference a variable of the requested type, a set only of parameters and inputs); a get is
 * then answered from the channel when every requested variable is published there, else by the
 * slave.  nvr = 0 is a call that does nothing.
 */
#include <string.h>

#include "front.h"
#include "inner.h"

#define GET(Name, T, TYPE)                                                                       \
    FMI2_Export fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[],         \
                                         size_t nvr, T value[])                                  \
    {                                                                                            \
        Shim *s = front_begin(c, FMU_FN_Get##Name);                                              \
        if (s == NULL) return fmi2Error;                                                         \
        if (fmu_guard_variables(&s->log, &front_variables, FMU_FN_Get##Name, vr, nvr, value,     \
                                TYPE, 0) != 0)                                                   \
            return fmi2Error;                                                                    \
        if (nvr == 0 || front_serve(s, vr, nvr, TYPE, value)) return fmi2OK;                     \
        return front_post(s, F.Get##Name(s->inner, vr, nvr, value));                             \
    }
GET(Real, fmi2Real, FMU_REAL)
GET(Integer, fmi2Integer, FMU_INTEGER)
GET(Boolean, fmi2Boolean, FMU_BOOLEAN)
#undef GET

#define SET(Name, T, TYPE)                                                                       \
    FMI2_Export fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[],         \
                                         size_t nvr, const T value[])                            \
    {                                                                                            \
        Shim *s = front_begin(c, FMU_FN_Set##Name);                                              \
        if (s == NULL) return fmi2Error;                                                         \
        if (fmu_guard_variables(&s->log, &front_variables, FMU_FN_Set##Name, vr, nvr, value,     \
                                TYPE, 1) != 0)                                                   \
            return fmi2Error;                                                                    \
        if (nvr == 0 || front_fast_set(s, vr, nvr, TYPE, value)) return fmi2OK;                 \
        front_touch_set(s, vr, nvr, TYPE);                                                       \
        return front_post(s, F.Set##Name(s->inner, vr, nvr, value));                             \
    }
SET(Real, fmi2Real, FMU_REAL)
SET(Integer, fmi2Integer, FMU_INTEGER)
SET(Boolean, fmi2Boolean, FMU_BOOLEAN)
#undef SET

/* The models have no String variables; the guard names the value reference. */
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[])
{
    Shim *s = front_begin(c, FMU_FN_GetString);
    if (s == NULL) return fmi2Error;
    if (fmu_guard_variables(&s->log, &front_variables, FMU_FN_GetString, vr, nvr, value,
                            FMU_STRING, 0) != 0)
        return fmi2Error;
    return nvr == 0 ? fmi2OK : front_post(s, F.GetString(s->inner, vr, nvr, value));
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[])
{
    Shim *s = front_begin(c, FMU_FN_SetString);
    if (s == NULL) return fmi2Error;
    /* only the front offers the channel: an address from the importer would be written to */
    for (size_t i = 0; vr != NULL && i < nvr; ++i) {
        if (vr[i] == SHIM_CHANNEL_VR) {
            fmu_log_error(&s->log, "fmi2SetString: the value reference %u is reserved by the FMU",
                          vr[i]);
            return fmi2Error;
        }
    }
    if (fmu_guard_variables(&s->log, &front_variables, FMU_FN_SetString, vr, nvr, value,
                            FMU_STRING, 1) != 0)
        return fmi2Error;
    if (nvr == 0) return fmi2OK;
    front_touch(s, 0);
    return front_post(s, F.SetString(s->inner, vr, nvr, value));
}
