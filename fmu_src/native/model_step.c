/* The native FMU's step (see model.h): the inputs' ramps checked and the uniform gust's hold,
 * the bounded advance, divergence as fmi2Discard (fmi_layer.Slave.do_step, AeroelasticAirfoil.step,
 * CoSimSession.set_input_rates; the messages are the slave's). */
#include <math.h>
#include <string.h>

#include "model.h"

static const int input_slot[AK_CHANNELS] = {NV_force_ext, NV_moment_ext, NV_gust, NV_flap_cmd};

/* CoSimSession._check_ramps and the uniform gust's hold (PiecewiseIntegrator.advance): the inputs
 * are the kernel's, with their slopes (the derivatives stay until the next set of the value); a ramp
 * that would leave an input's range refuses the step (-1). With the hold, channel 2's slope over
 * this step is (target - value now)/dt. Returns 1. */
static int apply_slopes(nat_model *m, double dt)
{
    nat_run *r = m->run;
    double sc[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
    ak_get_inputs(r->k, r->u0, r->u1);
    if (r->convected) {
        ak_line_get(r->k, sc, NULL, NULL);
    }
    for (int c = 0; c < AK_CHANNELS; ++c) {
        double from = r->u0[c], rate = r->u1[c], lim = nat_input_limit[c];
        if (c == 2 && r->convected) {
            from = sc[2] + sc[3] * (ak_time(r->k) - sc[1]), rate = sc[3];
        }
        double end = c == 2 && m->hold ? m->hold_target : from + rate * dt;
        if (c == 2 && m->hold) {
            from = 0.0, rate = 0.0;
        }
        if (!(fabs(end) <= lim)) {
            nat_error(m, "doStep refused: the derivative %g of %s takes it from %g to %g at the end of the step, "
                      "outside its valid range [%g, %g]", rate, nat_variables[input_slot[c]].name, from, end, -lim,
                      lim);
            return -1;
        }
    }
    if (m->hold) {
        r->u1[2] = (m->hold_target - r->u0[2]) / dt;
        ak_set_inputs(r->k, r->u0, r->u1);
    }
    return 1;
}

/* after a step: the inputs' values are where their ramps ended (the hold's end is its target) */
static void ramped_values(nat_model *m, int ok)
{
    nat_run *r = m->run;
    double sc[5];
    ak_get_inputs(r->k, r->u0, r->u1);
    if (m->hold && ok) {
        r->u0[2] = m->hold_target; /* exactly; its slope stays for the samples */
        ak_set_inputs(r->k, r->u0, r->u1);
    }
    for (int c = 0; c < AK_CHANNELS; ++c) {
        m->v[input_slot[c]] = r->u0[c];
    }
    if (r->convected) {
        ak_line_get(r->k, sc, NULL, NULL);
        m->v[NV_gust] = sc[2] + sc[3] * (ak_time(r->k) - sc[1]);
    }
    if (m->hold) {
        m->v[NV_gust] = m->hold_target;
    }
}

/* fmi_layer.Slave.do_step with AeroelasticAirfoil.step; the phase is the step phase (fmu_guard) */
fmi2Status nat_model_step(nat_model *m, double current, double dt)
{
    nat_run *r = m->run;
    fmi2Status st = fmi2OK;
    double t = ak_time(r->k), max_step = m->v[NV_max_step];
    char a[40], b[40];
    if (!m->warned_time && fabs(current - t) > 1e-9 * fmax(1.0, fabs(t))) {
        m->warned_time = 1;
        nat_warn(m, "doStep at tau = %s, but the FMU is at tau = %s; continuing from the FMU's state",
                 nat_repr(current, a, sizeof a), nat_repr(t, b, sizeof b));
        st = fmi2Warning;
    }
    double n = fmax(1.0, ceil(dt / max_step - 1e-9));
    if (n > NATIVE_MAX_INTERNAL_STEPS) {
        return nat_error(m, "doStep refused: a communication step of %g needs %.3g internal steps of at most "
                         "max_step = %g; one fmi2DoStep takes at most %d (split the step, or raise max_step)", dt, n,
                         max_step, NATIVE_MAX_INTERNAL_STEPS);
    }
    int slopes = apply_slopes(m, dt);
    if (slopes < 0) {
        return fmi2Error;
    }
    ak_info info = {0.0, 0.0, 0.0};
    int rc = ak_advance(r->k, dt, &info);
    ramped_values(m, rc == AK_OK);
    m->out_valid = 0;
    if (rc == AK_OK) {
        return st;
    }
    if (rc == AK_DIVERGED) { /* the slave wants to stop: fmi2Discard, fmi2Terminated */
        double rad = 180.0 / 3.14159265358979323846;
        ak_get_state(r->k, r->y, NULL);
        m->phase = FMU_STEP_FAILED;
        fmu_logf(&m->log, fmi2Discard, "logStatusDiscard",
                 "doStep stopped: divergent motion at tau = %.6g: the next internal step reaches |alpha| = %.4g deg, "
                 "|h| = %.4g (bounds %g deg, %g); the state is kept at alpha = %.4g deg, h = %.4g (U = %g)",
                 info.t, fabs(info.alpha) * rad, fabs(info.h), NATIVE_ALPHA_LIMIT * rad, NATIVE_H_LIMIT,
                 r->y[r->sys.i_alpha] * rad, r->y[r->sys.i_h], r->U);
        return fmi2Discard;
    }
    m->phase = FMU_ERROR;
    if (rc == AK_TOO_MANY_EVENTS) {
        return nat_error(m, "doStep failed at tau = %.10g: RuntimeError: more than %d switching events in one step "
                         "at t = %g", ak_time(r->k), AK_MAX_EVENTS, info.t);
    }
    return nat_error(m, "doStep failed at tau = %.10g: the kernel's status %d (%s)", ak_time(r->k), rc,
                     rc == AK_NO_MEMORY ? "out of memory" : "a bad argument");
}
