/* The pythonfmu front: what its entry points (front_*.c) share.
 *
 * build_fmu.py compiles the front once per FMU with a generated front_config.h (the GUID and
 * the variables of the FMU's modelDescription.xml, its log categories, the slave's reserved
 * value references and channel layout) and ships it as binaries/linux64/<id>.so; pythonfmu's
 * unchanged library sits next to it as <id>_pythonfmu.so (SHIM_INNER) and gets every FMI call
 * that passes the front's guards (fmu_guard.h).  docs/fmi_host.md describes what the front
 * does and why.
 *
 * The channel.  Each instance shares a small block of memory with its Python slave (the slave's
 * ``fmi_layer.Channel``: the same layout, checked at build time through SHIM_CHANNEL_SIZE).  The
 * front hands its address over with fmi2SetString on the reserved SHIM_CHANNEL_VR at
 * instantiation and after a reset; the slave binds it and from then on keeps there
 * - its phase (an FmuPhase), which the front's call-sequence guard reads;
 * - (written by the front) whether information messages reach the importer at all;
 * - the worst status it recorded during the current call, which the front reads and clears
 *   after every call (pythonfmu itself cannot return fmi2Error from Python code: do_step
 *   returning False becomes fmi2Discard, an exception fmi2Fatal, other return values are
 *   ignored);
 * - fmi2Terminated and fmi2LastSuccessfulTime (fmi2Get*Status answer from here);
 * - the largest serialized state the instance can have (fmi2DeSerializeFMUstate refuses a
 *   larger declared size before anything is read);
 * - the value of every model variable it has published, with a valid flag per slot
 *   (the variable's index in ModelVariables): fmi2Get* are answered from memory when every
 *   requested slot is valid.  The front clears the flags before passing on any call that may
 *   change them (only the outputs' flags for fmi2DoStep and a set of inputs), so a value
 *   served from memory is the one the slave would give; the slave publishes again at the end
 *   of each such call;
 * - the doStep fast path (front_fast.c): the run's kernel and its entry points, armed by the
 *   slave when the next step needs nothing of Python, disarmed by the front (front_touch)
 *   before any call that may change the run.
 * Messages: the front gives pythonfmu its own logger callback (front_inner_logger) and turns
 * pythonfmu's debug logging on, so that it sees every message and passes it on under FMI 2.0's
 * rules (fmu_log.h): warnings and errors whatever loggingOn, information only with logging on.
 */
#ifndef FRONT_H
#define FRONT_H

#include <stdint.h>

#include "fmi2Functions.h"
#include "fmu_guard.h"
#include "fmu_log.h"
#include "fmu_registry.h"
#include "front_config.h"

#ifndef SHIM_INNER
#error "define SHIM_INNER, the file name of the wrapped pythonfmu library"
#endif
#ifndef SHIM_GUID
#error "define SHIM_GUID, the guid of the FMU's modelDescription.xml"
#endif

/* slots of the outputs the fast path writes (fmi_layer.FAST_OUTPUT_SLOTS) */
#define SHIM_FAST_OUTPUTS 16
/* inputs it may set itself (fmi_layer.FAST_INPUT_SLOTS) */
#define SHIM_FAST_INPUTS 4

typedef struct {
    uint32_t magic;           /* SHIM_CHANNEL_MAGIC once the slave has bound the channel */
    int32_t status;           /* worst status the slave recorded during the current call */
    int32_t phase;            /* the slave's FmuPhase */
    int32_t terminated;       /* fmi2Terminated: the slave wants the simulation to stop */
    double last_time;         /* fmi2LastSuccessfulTime */
    uint64_t state_bytes_max; /* no serialized state of this instance is larger */
    uint64_t probe;           /* a state object the front asks the slave to check */
    int32_t n;                /* slots in use (the model's variables) */
    int32_t info;             /* information messages (logInfo) reach the logger: log them */
    uint8_t valid[SHIM_CHANNEL_SLOTS];
    double value[SHIM_CHANNEL_SLOTS];
    /* the doStep fast path (front_fast.c), armed by the slave: fast_kernel != 0 */
    uint64_t fast_kernel;  /* the run's ak_kernel; 0: every fmi2DoStep goes to the slave */
    uint64_t fast_advance; /* the kernel's ak_advance, ak_outputs and ak_time */
    uint64_t fast_outputs;
    uint64_t fast_time;
    uint64_t fast_map;     /* the run's ak_output_map */
    uint64_t fast_info;    /* the ak_info the slave reads after a failed step */
    uint64_t fast_work;    /* n doubles of work space for ak_outputs */
    double fast_max_step;  /* the slave's max_step and its limit of internal steps per doStep */
    double fast_step_limit;
    int32_t fast_status;   /* (front) the kernel's status of a fast step it did not finish */
    int32_t fast_n_out;    /* outputs of ak_outputs and their slots */
    int32_t fast_out_slot[SHIM_FAST_OUTPUTS];
    uint64_t fast_get_inputs; /* the kernel's ak_get_inputs and ak_set_inputs */
    uint64_t fast_set_inputs;
    int32_t fast_n_inputs;    /* the kernel's n_inputs (fast_work: 2 n_inputs doubles) */
    int32_t fast_n_set;       /* inputs the front sets itself: their slots, kernel channels, ranges */
    int32_t fast_set_slot[SHIM_FAST_INPUTS];
    int32_t fast_set_channel[SHIM_FAST_INPUTS];
    double fast_set_limit[SHIM_FAST_INPUTS];
    int32_t fast_inputs_dirty; /* (front) inputs set here since the slave last looked */
    int32_t fast_pad;
} Channel;

_Static_assert(sizeof(Channel) == SHIM_CHANNEL_SIZE, "Channel differs from fmi_layer.Channel");
_Static_assert(SHIM_PHASE_INSTANTIATED == FMU_INSTANTIATED && SHIM_PHASE_STEP == FMU_STEP_COMPLETE &&
                   SHIM_PHASE_FAILED == FMU_STEP_FAILED && SHIM_PHASE_ERROR == FMU_ERROR &&
                   SHIM_PHASE_INITIALIZATION == FMU_INITIALIZATION &&
                   SHIM_PHASE_TERMINATED == FMU_TERMINATED,
               "the slave's phase codes differ from FmuPhase");

typedef struct {
    fmi2Component inner;                   /* pythonfmu's instance */
    fmi2CallbackFunctions inner_callbacks; /* given to pythonfmu: the front's logger */
    FmuLog log;
    char *name;
    char *resources; /* the folder given to pythonfmu */
    int dead;        /* a pythonfmu call returned fmi2Fatal: the Python instance is gone */
    Channel *chan;   /* owned by the front, bound by the slave */
    int fast;        /* the fast path may be used (AIRFOIL_FMU_FAST_PATH at fmi2Instantiate) */
    uint64_t steps, fast_steps; /* fmi2DoStep calls that stepped, and those by the fast path */
    uint64_t fast_sets;         /* fmi2SetReal calls of inputs done by the fast path */
} Shim;

extern const FmuVariableTable front_variables;
extern const char *const front_log_categories[];
extern const size_t front_n_log_categories;
extern FmuRegistry front_instances; /* every live Shim */
extern FmuRegistry front_states;    /* every FMU state handed out and not freed */

/* The instance c if it is live, usable and fn is allowed in its phase; else NULL (after
 * logging why, when c is an instance of this FMU). */
Shim *front_begin(fmi2Component c, FmuFunction fn);

/* The worst of a forwarded call's own status and the status the slave recorded during it. */
fmi2Status front_post(Shim *s, fmi2Status st);

/* Before passing on a call that may change the values: clear the published flags (those of
 * the outputs only, if outputs_only) and disarm the fast path (the slave arms it again). */
void front_touch(Shim *s, int outputs_only);

/* Before passing on a set of these variables: a set of inputs changes them and the outputs
 * only, any other set may change every value. */
void front_touch_set(Shim *s, const fmi2ValueReference vr[], size_t nvr, FmuType type);

/* The doStep fast path (front_fast.c, docs/fmi_host.md): 1 if the step was taken here (the
 * outputs and fmi2LastSuccessfulTime published), 0 if it goes to the slave, -1 if the kernel
 * stopped (the status left in the channel's fast_status for the slave, the path disarmed). */
int front_fast_step(Shim *s, double t, double dt);

/* fmi2SetReal of held inputs while the fast path is armed (front_fast.c): 1 if the values were
 * set in the kernel here (the outputs and the inputs published), 0 if the call goes to the slave. */
int front_fast_set(Shim *s, const fmi2ValueReference vr[], size_t nvr, FmuType type,
                   const void *values);

/* AIRFOIL_FMU_FAST_PATH=0 in the environment at fmi2Instantiate: 0, else 1. */
int front_fast_wanted(void);

/* Offer the channel to the (new) Python instance; 0 if the slave bound it. */
int front_attach_channel(Shim *s);

/* fmi2Get<type> from memory: 1 if every vr was published (values written), else 0. */
int front_serve(const Shim *s, const fmi2ValueReference vr[], size_t nvr, FmuType type,
                void *values);

/* The logger pythonfmu calls (componentEnvironment: the Shim). */
void front_inner_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                        fmi2String category, fmi2String message, ...);

#endif
