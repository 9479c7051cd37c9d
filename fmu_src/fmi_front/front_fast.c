/* The pythonfmu front: the doStep fast path (see front.h and docs/fmi_host.md).
 *
 * After every call it handles, the AeroelasticAirfoil slave arms the fast path when the next
 * step needs nothing of Python (fmi_layer.Slave._arm): it puts into the channel the address of
 * its run's kernel (the library's compiled ak_kernel), of the kernel's C entry points ak_advance,
 * ak_outputs (kernel/outputs.c: the output map, the same the slave's Python path calls) and
 * ak_time, of the run's output map, of the failure record and of a work array, with the step
 * bounds of the slave.  A plain fmi2DoStep - the slave in the step phase, at the FMU's time,
 * within the limit of internal steps - is then taken here: the kernel advances, the outputs and
 * fmi2LastSuccessfulTime are written into the channel, and no Python runs.  The results are
 * those of the slave's path bit for bit: the same C functions on the same kernel.
 *
 * Anything else goes to the slave as before: a step at another time (the slave warns), one
 * longer than the limit (the slave refuses it), and every other call, before which the front
 * disarms the path (front_touch); the slave arms it again when it is done.  A step the kernel
 * does not finish (a divergent motion, too many events) disarms it, leaves the kernel's status
 * in fast_status and is passed to the slave, which raises what its own step would have raised
 * from the kernel's state and failure record (fmi2Discard, fmi2LastSuccessfulTime the last good
 * sub-step), without advancing again.
 *
 * Sets of the held inputs force_ext, moment_ext and (with the flap) flap_cmd while the path is
 * armed go to the kernel here too, as the session's set_input does them (the input held at the
 * value from now on, its slope 0), when the value is one the slave would take (finite, inside the
 * input's range); the outputs are published again and fast_inputs_dirty tells the slave, at its
 * next call, to read the inputs back from the kernel. Any other set (the gust, whose uniform form
 * goes by a first-order hold and whose convected form by the delay line; a refused value; a
 * parameter) goes to the slave, which logs what it refuses.
 *
 * AIRFOIL_FMU_FAST_PATH=0 in the environment at fmi2Instantiate switches the path off for that
 * instance (every step through Python: the reference of tests/test_fmu_fast_path.py).
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "front.h"
/* the types only: the front does not link the kernel, it calls it through the slave's addresses */
#include "../airfoil_rom/kernel/airfoil_kernel.h"

typedef int (*AdvanceFn)(ak_kernel *, double, ak_info *);
typedef int (*OutputsFn)(const ak_kernel *, const ak_output_map *, double *, double *);
typedef double (*TimeFn)(const ak_kernel *);
typedef void (*GetInputsFn)(const ak_kernel *, double *, double *);
typedef int (*SetInputsFn)(ak_kernel *, const double *, const double *);

int front_fast_wanted(void)
{
    const char *v = getenv("AIRFOIL_FMU_FAST_PATH");
    return !(v != NULL && strcmp(v, "0") == 0);
}

/* the kernel's outputs into their slots */
static void publish_outputs(Channel *ch, const ak_kernel *k)
{
    double out[AK_N_OUTPUTS];
    OutputsFn outputs = (OutputsFn)(uintptr_t)ch->fast_outputs;
    outputs(k, (const ak_output_map *)(uintptr_t)ch->fast_map, (double *)(uintptr_t)ch->fast_work, out);
    for (int i = 0; i < ch->fast_n_out; ++i) {
        int slot = ch->fast_out_slot[i];
        ch->value[slot] = out[i];
        ch->valid[slot] = 1;
    }
}

int front_fast_step(Shim *s, double t, double dt)
{
    Channel *ch = s->chan;
    if (!s->fast || ch->fast_kernel == 0 || ch->phase != SHIM_PHASE_STEP) return 0;
    if (ch->fast_n_out < 0 || ch->fast_n_out > AK_N_OUTPUTS) return 0;
    ak_kernel *k = (ak_kernel *)(uintptr_t)ch->fast_kernel;
    TimeFn time_of = (TimeFn)(uintptr_t)ch->fast_time;
    double now = time_of(k);
    /* the slave's tests, as it makes them (AeroelasticAirfoil.step, Slave.do_step) */
    if (fabs(t - now) > 1e-9 * fmax(1.0, fabs(now))) return 0;
    if (fmax(1.0, ceil(dt / ch->fast_max_step - 1e-9)) > ch->fast_step_limit) return 0;
    AdvanceFn advance = (AdvanceFn)(uintptr_t)ch->fast_advance;
    int st = advance(k, dt, (ak_info *)(uintptr_t)ch->fast_info);
    if (st != AK_OK) {
        ch->fast_kernel = 0;
        ch->fast_status = st;
        return -1;
    }
    publish_outputs(ch, k);
    ch->last_time = time_of(k);
    ++s->fast_steps;
    return 1;
}

/* The index among the front's settable inputs of a set of vr to v, or -1 if the slave must take
 * it: not such an input, or a value it would refuse (not finite, outside the input's range). */
static int settable(const Channel *ch, fmi2ValueReference vr, double v)
{
    for (int j = 0; j < ch->fast_n_set && j < SHIM_FAST_INPUTS; ++j) {
        if ((fmi2ValueReference)ch->fast_set_slot[j] != vr) continue;
        double lim = ch->fast_set_limit[j];
        return isfinite(v) && v >= -lim && v <= lim ? j : -1;
    }
    return -1;
}

int front_fast_set(Shim *s, const fmi2ValueReference vr[], size_t nvr, FmuType type,
                   const void *values)
{
    Channel *ch = s->chan;
    if (!s->fast || type != FMU_REAL || ch->fast_kernel == 0 || ch->phase != SHIM_PHASE_STEP)
        return 0;
    const double *v = values;
    for (size_t i = 0; i < nvr; ++i)
        if (settable(ch, vr[i], v[i]) < 0) return 0;
    ak_kernel *k = (ak_kernel *)(uintptr_t)ch->fast_kernel;
    GetInputsFn get = (GetInputsFn)(uintptr_t)ch->fast_get_inputs;
    SetInputsFn set = (SetInputsFn)(uintptr_t)ch->fast_set_inputs;
    double *u0 = (double *)(uintptr_t)ch->fast_work, *u1 = u0 + ch->fast_n_inputs;
    /* the session's set_input of each, in order: the input held at v from now on (its slope 0) */
    for (size_t i = 0; i < nvr; ++i) {
        int j = settable(ch, vr[i], v[i]);
        get(k, u0, u1);
        u0[ch->fast_set_channel[j]] = v[i];
        u1[ch->fast_set_channel[j]] = 0.0;
        set(k, u0, u1); /* finite values: AK_OK */
        ch->value[ch->fast_set_slot[j]] = v[i];
        ch->valid[ch->fast_set_slot[j]] = 1;
    }
    ch->fast_inputs_dirty = 1;
    publish_outputs(ch, k);
    ++s->fast_sets;
    return 1;
}
