/* The pythonfmu front: an instance's life cycle (instantiate, set-up, initialization, terminate,
 * reset, free) and its debug logging.  See front.h and docs/fmi_host.md.
 *
 * fmi2Instantiate refuses (NULL, with the reason logged through the importer's logger)
 * fmi2ModelExchange, a GUID other than SHIM_GUID and a resource location that is not a local
 * folder holding the FMU's slavemodule.txt (fmu_uri.h).  If the process has no Python
 * interpreter yet, the front starts it and never finalises it (python_host.h).  The resource
 * folder that pythonfmu puts at the front of sys.path for its import of the entry module is
 * removed again as soon as the instance exists, so the host's imports are never resolved in
 * the FMU's folder.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "front.h"
#include "fmu_uri.h"
#include "inner.h"
#include "python_host.h"

#define PATH_LEN 1024
#define MSG_LEN 4096

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

/* The resource folder for pythonfmu; 0 on success, else -1 with the reason in err. */
static int resource_folder(const char *uri, char *path, size_t n, char *err, size_t en)
{
    if (fmu_uri_to_folder(uri, path, n, err, en) != 0) return -1;
    /* pythonfmu 0.7.0 replaces "%20" by a space and removes "file://" in what it is given */
    if (strstr(path, "%20") != NULL || strstr(path, "file://") != NULL) {
        snprintf(err, en,
                 "the resource folder '%s' contains '%%20' or 'file://', which pythonfmu 0.7.0 "
                 "would rewrite: move the FMU to another folder",
                 path);
        return -1;
    }
    char marker[PATH_LEN + 32];
    snprintf(marker, sizeof marker, "%s/slavemodule.txt", path);
    if (!fmu_is_file(marker)) {
        snprintf(err, en,
                 "'%s' (fmuResourceLocation '%s') is not the resources folder of a pythonfmu FMU: "
                 "it has no slavemodule.txt",
                 path, uri);
        return -1;
    }
    return 0;
}

static void free_shim(Shim *s)
{
    free(s->chan);
    free(s->resources);
    free(s->name);
    free(s);
}

/* A Shim around a new pythonfmu instance with the channel bound, or NULL (after logging). */
static Shim *new_instance(fmi2String instanceName, fmi2String fmuGUID, const char *path,
                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                          fmi2Boolean loggingOn)
{
    Shim *s = calloc(1, sizeof(Shim));
    if (s == NULL) return NULL;
    s->name = strdup(instanceName != NULL ? instanceName : "");
    s->resources = strdup(path);
    if (s->name == NULL || s->resources == NULL) {
        free_shim(s);
        return NULL;
    }
    fmu_log_init(&s->log, functions, s->name, loggingOn, front_log_categories,
                 front_n_log_categories);
    s->fast = front_fast_wanted();
    s->inner_callbacks = *functions;
    s->inner_callbacks.logger = front_inner_logger;
    s->inner_callbacks.componentEnvironment = s;
    s->inner_callbacks.stepFinished = NULL;
    /* pythonfmu logs everything to the front, which passes it on under FMI's rules */
    s->inner = F.Instantiate(s->name, fmi2CoSimulation, fmuGUID, path, &s->inner_callbacks,
                             visible, fmi2True);
    python_host_forget_path(path);
    if (s->inner == NULL) {
        fmu_log_error(&s->log,
                      "fmi2Instantiate: pythonfmu could not create the Python slave from %s (its "
                      "reason above); the host's Python must import numpy and scipy (PYTHONPATH)",
                      path);
        free_shim(s);
        return NULL;
    }
    if (front_attach_channel(s) != 0 || fmu_registry_add(&front_instances, s) != 0) {
        fmu_log_error(&s->log, "fmi2Instantiate: the Python slave did not bind the front's channel");
        if (!s->dead) F.FreeInstance(s->inner);
        free_shim(s);
        return NULL;
    }
    return s;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (functions == NULL) return NULL; /* FMI 2.0 requires the callbacks: nothing to log to */
    FmuLog boot;
    fmu_log_init(&boot, functions, instanceName, loggingOn, front_log_categories,
                 front_n_log_categories);
#define REFUSE(...)                                                                              \
    do {                                                                                         \
        fmu_log_error(&boot, "fmi2Instantiate: " __VA_ARGS__);                                   \
        return NULL;                                                                             \
    } while (0)
    if (fmuType != fmi2CoSimulation)
        REFUSE("this FMU supports co-simulation only (fmuType %d is not fmi2CoSimulation)",
               (int)fmuType);
    if (fmuGUID == NULL || strcmp(fmuGUID, SHIM_GUID) != 0)
        REFUSE("the GUID '%s' is not this FMU's GUID '%s' (from its modelDescription.xml)",
               fmuGUID != NULL ? fmuGUID : "(null)", SHIM_GUID);
    char path[PATH_LEN], err[MSG_LEN], note[MSG_LEN];
    if (resource_folder(fmuResourceLocation, path, sizeof path, err, sizeof err) != 0)
        REFUSE("%s", err);
    if (python_host_start(err, sizeof err, note, sizeof note) != 0) REFUSE("%s", err);
    if (note[0] != '\0') fmu_log_warning(&boot, "fmi2Instantiate: %s", note);
    if (inner_load(SHIM_INNER, err, sizeof err) != 0) REFUSE("%s", err);
#undef REFUSE
    return new_instance(instanceName, fmuGUID, path, functions, visible, loggingOn);
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    if (!fmu_registry_remove(&front_instances, c)) return; /* NULL, unknown or freed already */
    Shim *s = c;
    /* after fmi2Fatal pythonfmu has released the instance's Python objects already and its
     * destructor would release them again: the small C++ object is left alone */
    if (!s->dead) F.FreeInstance(s->inner);
    free_shim(s);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                                           const fmi2String categories[])
{
    Shim *s = front_begin(c, FMU_FN_SetDebugLogging);
    if (s == NULL) return fmi2Error;
    fmi2Status st = fmu_log_set_debug(&s->log, loggingOn, n, categories);
    s->chan->info = fmu_log_wants(&s->log, fmi2OK, "logInfo"); /* the slave skips the others */
    return st;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Shim *s = front_begin(c, FMU_FN_SetupExperiment);
    if (s == NULL) return fmi2Error;
    front_touch(s, 0);
    return front_post(s, F.SetupExperiment(s->inner, toleranceDefined, tolerance, startTime,
                                           stopTimeDefined, stopTime));
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Shim *s = front_begin(c, FMU_FN_EnterInitializationMode);
    if (s == NULL) return fmi2Error;
    front_touch(s, 0);
    return front_post(s, F.EnterInitializationMode(s->inner));
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Shim *s = front_begin(c, FMU_FN_ExitInitializationMode);
    if (s == NULL) return fmi2Error;
    front_touch(s, 0);
    return front_post(s, F.ExitInitializationMode(s->inner));
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    Shim *s = front_begin(c, FMU_FN_Terminate);
    if (s == NULL) return fmi2Error;
    s->chan->fast_kernel = 0;
    if (s->steps > 0)
        fmu_logf(&s->log, fmi2OK, "logInfo",
                 "fmi2Terminate: %llu of %llu steps were taken by the doStep fast path, and "
                 "%llu sets of inputs%s",
                 (unsigned long long)s->fast_steps, (unsigned long long)s->steps,
                 (unsigned long long)s->fast_sets, s->fast ? "" : " (off: AIRFOIL_FMU_FAST_PATH=0)");
    return front_post(s, F.Terminate(s->inner));
}

/* pythonfmu's reset makes a new Python instance: offer it the channel again */
FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    Shim *s = front_begin(c, FMU_FN_Reset);
    if (s == NULL) return fmi2Error;
    front_touch(s, 0);
    s->steps = s->fast_steps = s->fast_sets = 0;
    fmi2Status st = F.Reset(s->inner);
    if (st >= fmi2Fatal) s->dead = 1;
    if (st >= fmi2Error) return st;
    if (front_attach_channel(s) != 0) {
        /* the channel's phase stays 0: every call but fmi2FreeInstance is refused */
        fmu_log_error(&s->log, "fmi2Reset: the new Python slave did not bind the front's channel");
        return fmi2Error;
    }
    return st;
}
