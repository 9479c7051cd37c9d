#!/usr/bin/env python3
"""Build ``dist/AeroelasticAirfoil.fmu``: FMI 2.0 co-simulation, from the pythonfmu slave in fmu_src/.

Usage::

    python build_fmu.py [--dest DIR] [--no-status-front]

Steps:

1. Stage the FMU's resources: a copy of the ``airfoil_rom`` package source (so
   that the FMU needs only numpy and scipy in the importer's Python), and a data
   folder ``airfoil_fmu_data/`` with the default lattice's basis
   (``airfoil_rom.export_basis``, so that initialisation does not compute a
   matrix logarithm) and ``build.json``: the start values, among them
   U = 0.3 U_L with the linear flutter speed U_L of the default model computed
   here by the library, and the digest of the bundled sources.
2. Compile the status front (C source below; needs a C compiler, ``$CC`` or
   ``cc``): pythonfmu 0.7.0's binary cannot return fmi2Error from Python code,
   the front forwards every FMI call to it and returns the status the slave
   recorded (see the slave's docstring); it also prevents that binary's
   use-after-free at process exit.
3. ``pythonfmu.FmuBuilder.build_FMU`` with canHandleVariableCommunicationStepSize,
   canGetAndSetFMUstate and canSerializeFMUstate. The slave's ``to_xml`` adds
   units, display units, UnitDefinitions and a complete ModelStructure
   (Outputs with dependencies, InitialUnknowns) to what pythonfmu writes.
4. Put the front in as ``binaries/linux64/AeroelasticAirfoil.so`` (pythonfmu's
   library next to it as ``AeroelasticAirfoil_pythonfmu.so``).
5. Check the model description (every variable with description and unit, the
   capability flags) and ``fmpy.validation.validate_fmu``; any problem fails the build.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from xml.etree import ElementTree

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "fmu_src"
SCRIPT = SRC / "aeroelastic_airfoil_fmu.py"
PACKAGE = SRC / "airfoil_rom"
MODEL_IDENTIFIER = "AeroelasticAirfoil"
INNER_LIBRARY = f"{MODEL_IDENTIFIER}_pythonfmu.so"
PYTHONFMU_VERSION = "0.7.0"

REQUIRED_FLAGS = {
    "canHandleVariableCommunicationStepSize": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
}

STATUS_FRONT_SOURCE = r"""/* Status front for a pythonfmu 0.7.0 co-simulation FMU (FMI 2.0).
 *
 * pythonfmu's native wrapper cannot return fmi2Error from Python code: the
 * return value of exit_initialization_mode and of the setters is ignored,
 * do_step returning False becomes fmi2Discard, and an exception becomes
 * fmi2Fatal and frees the Python instance.  This library exports the FMI 2.0
 * co-simulation functions, forwards each call to the unchanged pythonfmu
 * library (SHIM_INNER, in the same folder), and after a call that reached the
 * Python slave asks the slave - through fmi2GetInteger on the reserved value
 * reference SHIM_STATUS_VR, which is not a model variable - for the worst
 * status it recorded during that call.  fmi2Warning, fmi2Discard and
 * fmi2Error recorded by the slave are returned to the importer.  When the
 * importer has debug logging off, an error's message (fmi2GetString on
 * SHIM_MESSAGE_VR) is passed to its logger callback, so that errors are
 * reported whatever the logging settings.  See finalize_inner for the exit fix.
 *
 * With SHIM_CHANNEL_VR defined, the front also gives each instance a small
 * shared channel (Channel below) and hands its address to the slave through
 * fmi2SetString on SHIM_CHANNEL_VR at instantiation and after a reset.  A slave
 * that binds it (and writes SHIM_CHANNEL_MAGIC) keeps its recorded status there,
 * so the front reads it from memory instead of calling into Python after every
 * call, and publishes its outputs after each step: fmi2GetReal of those value
 * references is then answered from memory.  The front clears the published
 * flag before it passes on any call that may change the slave's state, inputs
 * or parameters, so a value served from memory is the one the slave would give.
 * A slave that does not bind the channel keeps the fmi2GetInteger status path.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef SHIM_INNER
#error "define SHIM_INNER, the file name of the wrapped pythonfmu library"
#endif
#ifndef SHIM_STATUS_VR
#error "define SHIM_STATUS_VR"
#endif
#ifndef SHIM_MESSAGE_VR
#error "define SHIM_MESSAGE_VR"
#endif

#define EXPORT __attribute__((visibility("default")))
#include <stdint.h>

/* FMI 2.0 platform types (fmi2TypesPlatform "default") */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* ---- the wrapped library ------------------------------------------------ */

static struct {
    const char *(*GetTypesPlatform)(void);
    const char *(*GetVersion)(void);
    fmi2Status (*SetDebugLogging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*FreeInstance)(fmi2Component);
    fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                                  fmi2Real);
    fmi2Status (*EnterInitializationMode)(fmi2Component);
    fmi2Status (*ExitInitializationMode)(fmi2Component);
    fmi2Status (*Terminate)(fmi2Component);
    fmi2Status (*Reset)(fmi2Component);
    fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
    fmi2Status (*GetInteger)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
    fmi2Status (*GetBoolean)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
    fmi2Status (*GetString)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
    fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
    fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference[], size_t,
                             const fmi2Integer[]);
    fmi2Status (*SetBoolean)(fmi2Component, const fmi2ValueReference[], size_t,
                             const fmi2Boolean[]);
    fmi2Status (*SetString)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
    fmi2Status (*GetFMUstate)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*SetFMUstate)(fmi2Component, fmi2FMUstate);
    fmi2Status (*FreeFMUstate)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*SerializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t *);
    fmi2Status (*SerializeFMUstate)(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
    fmi2Status (*DeSerializeFMUstate)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);
    fmi2Status (*GetDirectionalDerivative)(fmi2Component, const fmi2ValueReference[], size_t,
                                           const fmi2ValueReference[], size_t, const fmi2Real[],
                                           fmi2Real[]);
    fmi2Status (*SetRealInputDerivatives)(fmi2Component, const fmi2ValueReference[], size_t,
                                          const fmi2Integer[], const fmi2Real[]);
    fmi2Status (*GetRealOutputDerivatives)(fmi2Component, const fmi2ValueReference[], size_t,
                                           const fmi2Integer[], fmi2Real[]);
    fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*CancelStep)(fmi2Component);
    fmi2Status (*GetStatus)(fmi2Component, const fmi2StatusKind, fmi2Status *);
    fmi2Status (*GetRealStatus)(fmi2Component, const fmi2StatusKind, fmi2Real *);
    fmi2Status (*GetIntegerStatus)(fmi2Component, const fmi2StatusKind, fmi2Integer *);
    fmi2Status (*GetBooleanStatus)(fmi2Component, const fmi2StatusKind, fmi2Boolean *);
    fmi2Status (*GetStringStatus)(fmi2Component, const fmi2StatusKind, fmi2String *);
} F;

static void *inner_lib = NULL;
static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;
static void (*inner_finalize)(void) = NULL;

/* pythonfmu 0.7.0 keeps its Python-state holder in a static std::shared_ptr and
 * resets it again from an ELF destructor (finalizePythonInterpreter).  At process
 * exit the C++ exit handlers destroy the shared_ptr first, so the destructor then
 * writes into freed memory, which corrupts the heap: the host aborts at exit
 * ("corrupted double-linked list", seen from libgfortran's exit-time free).  The
 * library cannot be unloaded (C++ unique symbols), so this happens in every host.
 * Calling finalizePythonInterpreter from an exit handler registered after the
 * library was loaded - exit handlers run last-registered first - resets the
 * shared_ptr while it is alive; the later destructor then finds it empty. */
static void finalize_inner(void)
{
    if (inner_finalize != NULL) inner_finalize();
}

/* Load SHIM_INNER from this library's folder; 0 on success, else a message in err. */
static int load_inner(char *err, size_t n)
{
    int rc = 0;
    pthread_mutex_lock(&load_lock);
    if (inner_lib != NULL) goto done;
    Dl_info info;
    if (!dladdr((void *)&load_inner, &info) || info.dli_fname == NULL) {
        snprintf(err, n, "cannot locate the FMU's binary folder");
        rc = -1;
        goto done;
    }
    size_t len = strlen(info.dli_fname);
    char *path = malloc(len + sizeof(SHIM_INNER) + 2);
    if (path == NULL) {
        snprintf(err, n, "out of memory");
        rc = -1;
        goto done;
    }
    strcpy(path, info.dli_fname);
    char *slash = strrchr(path, '/');
    if (slash != NULL) slash[1] = '\0'; else path[0] = '\0';
    strcat(path, SHIM_INNER);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        const char *e = dlerror();
        snprintf(err, n, "cannot load %s: %s", path, e ? e : "unknown error");
        free(path);
        rc = -1;
        goto done;
    }
    free(path);
#define LOAD(name)                                                                   \
    do {                                                                             \
        *(void **)(&F.name) = dlsym(lib, "fmi2" #name);                              \
        if (F.name == NULL) {                                                        \
            snprintf(err, n, "the wrapped library lacks fmi2" #name);                \
            rc = -1;                                                                 \
        }                                                                            \
    } while (0)
    LOAD(GetTypesPlatform); LOAD(GetVersion); LOAD(SetDebugLogging); LOAD(Instantiate);
    LOAD(FreeInstance); LOAD(SetupExperiment); LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode); LOAD(Terminate); LOAD(Reset); LOAD(GetReal);
    LOAD(GetInteger); LOAD(GetBoolean); LOAD(GetString); LOAD(SetReal); LOAD(SetInteger);
    LOAD(SetBoolean); LOAD(SetString); LOAD(GetFMUstate); LOAD(SetFMUstate);
    LOAD(FreeFMUstate); LOAD(SerializedFMUstateSize); LOAD(SerializeFMUstate);
    LOAD(DeSerializeFMUstate); LOAD(GetDirectionalDerivative); LOAD(SetRealInputDerivatives);
    LOAD(GetRealOutputDerivatives); LOAD(DoStep); LOAD(CancelStep); LOAD(GetStatus);
    LOAD(GetRealStatus); LOAD(GetIntegerStatus); LOAD(GetBooleanStatus); LOAD(GetStringStatus);
#undef LOAD
    if (rc != 0) {
        dlclose(lib);
        goto done;
    }
    /* kept loaded until the process ends, like the Python objects it owns */
    inner_lib = lib;
    *(void **)(&inner_finalize) = dlsym(lib, "finalizePythonInterpreter");
    if (inner_finalize != NULL) atexit(finalize_inner);
done:
    pthread_mutex_unlock(&load_lock);
    return rc;
}

/* ---- one instance ------------------------------------------------------- */

#ifdef SHIM_CHANNEL_VR
/* Shared with the slave: the layout of its _Channel ctypes structure. */
typedef struct {
    unsigned int magic;  /* SHIM_CHANNEL_MAGIC once the slave has bound the channel */
    int status;          /* worst status the slave recorded during the current call */
    int valid;           /* value[:n] are the outputs vr[:n] at the current state */
    int n;
    fmi2ValueReference vr[SHIM_CHANNEL_SLOTS];
    double value[SHIM_CHANNEL_SLOTS];
} Channel;
#endif

typedef struct {
    fmi2Component inner;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    int logging_on;
#ifdef SHIM_CHANNEL_VR
    Channel *mem;   /* owned by the front */
    Channel *chan;  /* mem once the slave has bound it, else NULL */
#endif
} Shim;

#define SHIM(c) ((Shim *)(c))
#define CHECK(c)                                                                     \
    do {                                                                             \
        if ((c) == NULL) return fmi2Error;                                           \
    } while (0)

/* Pass msg to the importer's logger with '%' escaped (the message is a format). */
static void log_raw(Shim *s, fmi2Status status, const char *category, const char *msg)
{
    if (s->logger == NULL || msg == NULL) return;
    size_t n = 0;
    for (const char *p = msg; *p; ++p) n += (*p == '%') ? 2 : 1;
    char *buf = malloc(n + 1);
    if (buf == NULL) return;
    char *q = buf;
    for (const char *p = msg; *p; ++p) {
        *q++ = *p;
        if (*p == '%') *q++ = '%';
    }
    *q = '\0';
    s->logger(s->env, s->name, status, category, buf);
    free(buf);
}

/* Ask the slave (a call into Python) for the status it recorded, which it then forgets. */
static fmi2Status query_status(Shim *s, fmi2Integer *recorded)
{
    const fmi2ValueReference vr = SHIM_STATUS_VR;
    return F.GetInteger(s->inner, &vr, 1, recorded);
}

/* The worst of the call's own status and the status the slave recorded during it. */
static fmi2Status post_ex(Shim *s, fmi2Status st, int fetch_message)
{
    if (st >= fmi2Error) return st;
    fmi2Integer recorded = 0;
#ifdef SHIM_CHANNEL_VR
    if (s->chan != NULL) {
        recorded = s->chan->status;
        s->chan->status = 0;
    } else
#endif
    {
        fmi2Status q = query_status(s, &recorded);
        if (q >= fmi2Error) return q;
    }
    if (recorded <= (fmi2Integer)st || recorded > (fmi2Integer)fmi2Error) return st;
    if (recorded == fmi2Error && fetch_message && !s->logging_on) {
        const fmi2ValueReference mvr = SHIM_MESSAGE_VR;
        fmi2String msg = NULL;
        if (F.GetString(s->inner, &mvr, 1, &msg) == fmi2OK && msg != NULL && msg[0] != '\0') {
            char *copy = strdup(msg);
            if (copy != NULL) {
                log_raw(s, fmi2Error, "logStatusError", copy);
                free(copy);
            }
        }
    }
    return (fmi2Status)recorded;
}

static fmi2Status post(Shim *s, fmi2Status st) { return post_ex(s, st, 1); }

/* Before a call that may change the slave's state, inputs or parameters. */
static void touch(Shim *s)
{
#ifdef SHIM_CHANNEL_VR
    if (s->chan != NULL) s->chan->valid = 0;
#else
    (void)s;
#endif
}

/* Offer the channel to the (new) Python instance; keep it if the slave binds it. */
static void attach_channel(Shim *s)
{
#ifdef SHIM_CHANNEL_VR
    s->chan = NULL;
    if (s->mem == NULL) s->mem = malloc(sizeof(Channel));
    if (s->mem == NULL) return;
    memset(s->mem, 0, sizeof(Channel));
    char address[32];
    snprintf(address, sizeof address, "%llu", (unsigned long long)(uintptr_t)s->mem);
    const fmi2ValueReference vr = SHIM_CHANNEL_VR;
    fmi2String value = address;
    fmi2Status st = F.SetString(s->inner, &vr, 1, &value);
    if (st <= fmi2Warning && s->mem->magic == SHIM_CHANNEL_MAGIC) {
        s->chan = s->mem;
    } else if (st < fmi2Error) { /* not bound: drop what the slave recorded about it */
        fmi2Integer recorded = 0;
        query_status(s, &recorded);
    }
#else
    (void)s;
#endif
}

#ifdef SHIM_CHANNEL_VR
/* Outputs from the channel if every vr is published there; 1 if served. */
static int serve_real(Shim *s, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    const Channel *ch = s->chan;
    if (ch == NULL || !ch->valid) return 0;
    for (size_t i = 0; i < nvr; ++i) {
        int k = 0;
        while (k < ch->n && ch->vr[k] != vr[i]) ++k;
        if (k == ch->n) return 0;
        value[i] = ch->value[k];
    }
    return 1;
}
#endif

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                     fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn)
{
    char err[1024];
    if (load_inner(err, sizeof err) != 0) {
        if (functions != NULL && functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal,
                              "logStatusFatal", "%s", err);
        return NULL;
    }
    Shim *s = calloc(1, sizeof(Shim));
    if (s == NULL) return NULL;
    s->name = strdup(instanceName != NULL ? instanceName : "");
    if (functions != NULL) {
        s->logger = functions->logger;
        s->env = functions->componentEnvironment;
    }
    s->logging_on = loggingOn ? 1 : 0;
    s->inner = F.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions,
                             visible, loggingOn);
    if (s->inner == NULL) {
        free(s->name);
        free(s);
        return NULL;
    }
    attach_channel(s);
    return s;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (c == NULL) return;
    F.FreeInstance(SHIM(c)->inner);
#ifdef SHIM_CHANNEL_VR
    free(SHIM(c)->mem);  /* the slave is gone: nobody writes it any more */
#endif
    free(SHIM(c)->name);
    free(c);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                                      const fmi2String categories[])
{
    CHECK(c);
    SHIM(c)->logging_on = loggingOn ? 1 : 0;
    return F.SetDebugLogging(SHIM(c)->inner, loggingOn, n, categories);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                      fmi2Real tolerance, fmi2Real startTime,
                                      fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    CHECK(c);
    touch(SHIM(c));
    return post(SHIM(c), F.SetupExperiment(SHIM(c)->inner, toleranceDefined, tolerance,
                                           startTime, stopTimeDefined, stopTime));
}

#define FORWARD0(name)                                                               \
    EXPORT fmi2Status fmi2##name(fmi2Component c)                                    \
    {                                                                                \
        CHECK(c);                                                                    \
        touch(SHIM(c));                                                              \
        return post(SHIM(c), F.name(SHIM(c)->inner));                                \
    }
FORWARD0(EnterInitializationMode)
FORWARD0(ExitInitializationMode)
FORWARD0(Terminate)
#undef FORWARD0

/* pythonfmu's reset makes a new Python instance: offer it the channel again */
EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK(c);
    touch(SHIM(c));
    fmi2Status st = F.Reset(SHIM(c)->inner);
    if (st < fmi2Error) attach_channel(SHIM(c));
    return post(SHIM(c), st);
}

#define FORWARD_ARRAY(name, T, TOUCH)                                                \
    EXPORT fmi2Status fmi2##name(fmi2Component c, const fmi2ValueReference vr[],     \
                                 size_t nvr, T value[])                              \
    {                                                                                \
        CHECK(c);                                                                    \
        if (TOUCH) touch(SHIM(c));                                                   \
        return post(SHIM(c), F.name(SHIM(c)->inner, vr, nvr, value));                \
    }
FORWARD_ARRAY(GetInteger, fmi2Integer, 0)
FORWARD_ARRAY(GetBoolean, fmi2Boolean, 0)
FORWARD_ARRAY(SetReal, const fmi2Real, 1)
FORWARD_ARRAY(SetInteger, const fmi2Integer, 1)
FORWARD_ARRAY(SetBoolean, const fmi2Boolean, 1)
#undef FORWARD_ARRAY

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                const fmi2String value[])
{
    CHECK(c);
#ifdef SHIM_CHANNEL_VR
    /* only the front offers the channel: an address from the importer would be written to */
    for (size_t i = 0; i < nvr; ++i) {
        if (vr != NULL && vr[i] == SHIM_CHANNEL_VR) {
            log_raw(SHIM(c), fmi2Error, "logStatusError",
                    "fmi2SetString: the value reference is reserved by the FMU");
            return fmi2Error;
        }
    }
#endif
    touch(SHIM(c));
    return post(SHIM(c), F.SetString(SHIM(c)->inner, vr, nvr, value));
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                              fmi2Real value[])
{
    CHECK(c);
#ifdef SHIM_CHANNEL_VR
    if (serve_real(SHIM(c), vr, nvr, value)) return fmi2OK;
#endif
    return post(SHIM(c), F.GetReal(SHIM(c)->inner, vr, nvr, value));
}

/* fetching the message would free the strings this call returns */
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                fmi2String value[])
{
    CHECK(c);
    return post_ex(SHIM(c), F.GetString(SHIM(c)->inner, vr, nvr, value), 0);
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    CHECK(c);
    return post(SHIM(c), F.GetFMUstate(SHIM(c)->inner, state));
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    CHECK(c);
    touch(SHIM(c));
    return post(SHIM(c), F.SetFMUstate(SHIM(c)->inner, state));
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    CHECK(c);
    return F.FreeFMUstate(SHIM(c)->inner, state);
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    CHECK(c);
    return F.SerializedFMUstateSize(SHIM(c)->inner, state, size);
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                        size_t size)
{
    CHECK(c);
    return F.SerializeFMUstate(SHIM(c)->inner, state, bytes, size);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                          fmi2FMUstate *state)
{
    CHECK(c);
    return F.DeSerializeFMUstate(SHIM(c)->inner, bytes, size, state);
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                               const fmi2ValueReference vUnknown[], size_t nU,
                                               const fmi2ValueReference vKnown[], size_t nK,
                                               const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    CHECK(c);
    return F.GetDirectionalDerivative(SHIM(c)->inner, vUnknown, nU, vKnown, nK, dvKnown,
                                      dvUnknown);
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t nvr, const fmi2Integer order[],
                                              const fmi2Real value[])
{
    CHECK(c);
    touch(SHIM(c));
    return F.SetRealInputDerivatives(SHIM(c)->inner, vr, nvr, order, value);
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t nvr, const fmi2Integer order[],
                                               fmi2Real value[])
{
    CHECK(c);
    return F.GetRealOutputDerivatives(SHIM(c)->inner, vr, nvr, order, value);
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    CHECK(c);
    touch(SHIM(c));
    return post(SHIM(c), F.DoStep(SHIM(c)->inner, currentCommunicationPoint,
                                  communicationStepSize, noSetFMUStatePriorToCurrentPoint));
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c)
{
    CHECK(c);
    touch(SHIM(c));
    return F.CancelStep(SHIM(c)->inner);
}

#define FORWARD_STATUS(name, T)                                                      \
    EXPORT fmi2Status fmi2##name(fmi2Component c, const fmi2StatusKind s, T *value)  \
    {                                                                                \
        CHECK(c);                                                                    \
        return F.name(SHIM(c)->inner, s, value);                                     \
    }
FORWARD_STATUS(GetStatus, fmi2Status)
FORWARD_STATUS(GetRealStatus, fmi2Real)
FORWARD_STATUS(GetIntegerStatus, fmi2Integer)
FORWARD_STATUS(GetBooleanStatus, fmi2Boolean)
FORWARD_STATUS(GetStringStatus, fmi2String)
#undef FORWARD_STATUS
"""


def _slave_module():
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    import aeroelastic_airfoil_fmu

    return aeroelastic_airfoil_fmu


def _library():
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    import airfoil_rom
    import airfoil_rom.fmu_adapter

    return airfoil_rom, airfoil_rom.fmu_adapter


def stage_resources(stage: Path, status_front: bool) -> dict:
    """Write the package copy and the data folder into ``stage``; return build.json's content."""
    slave = _slave_module()
    ar, adapter = _library()
    pkg = stage / slave.PACKAGE_DIR
    shutil.copytree(PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
    data = stage / slave.DATA_DIR
    data.mkdir()
    lattice = ar.LatticeParams()
    basis_file = ar.export_basis(lattice, data)
    U_L = ar.flutter_speed(section=ar.SectionParams(), lattice=lattice, rom=ar.RomParams()).speed
    U_default = adapter.DEFAULT_SPEED_FRACTION * U_L
    info = {
        "model": MODEL_IDENTIFIER,
        "library_version": ar.__version__,
        "source_digest": slave._source_digest(pkg),
        "U_flutter": U_L,
        "speed_fraction": adapter.DEFAULT_SPEED_FRACTION,
        "U_default": U_default,
        "parameter_defaults": adapter.parameter_defaults(U=U_default),
        "lattice": {
            "n_chord": lattice.n_chord,
            "n_wake": lattice.n_wake,
            "relaxation": lattice.relaxation,
            "shedding": lattice.shedding,
        },
        "basis_file": basis_file.name,
        "status_front": status_front,
        "python_built_with": platform.python_version(),
    }
    (data / slave.BUILD_INFO).write_text(json.dumps(info, indent=2, sort_keys=True) + "\n")
    return info


def compile_status_front(
    out_dir: Path, cc: str | None = None, model_identifier: str = MODEL_IDENTIFIER, slave=None
) -> Path:
    """Compile the status front into ``out_dir``; RuntimeError if that is not possible."""
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise RuntimeError(
            f"the status front is built for Linux x86-64 only, not {platform.system()} {platform.machine()}"
        )
    cc = cc or os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise RuntimeError("no C compiler found (set $CC)")
    slave = slave or _slave_module()
    src = out_dir / "status_front.c"
    src.write_text(STATUS_FRONT_SOURCE)
    lib = out_dir / f"{model_identifier}.so"
    # -z nodelete: like pythonfmu's library (which C++ unique symbols keep loaded), the front
    # stays loaded until the process exits, so its exit handler runs at exit, not at dlclose
    cmd = [
        cc,
        "-shared",
        "-fPIC",
        "-O2",
        "-Wall",
        "-Wextra",
        "-fvisibility=hidden",
        "-Wl,-z,nodelete",
        f'-DSHIM_INNER="{model_identifier}_pythonfmu.so"',
        f"-DSHIM_STATUS_VR={slave.STATUS_VR}u",
        f"-DSHIM_MESSAGE_VR={slave.MESSAGE_VR}u",
    ]
    if hasattr(slave, "CHANNEL_VR"):  # the slave can bind the shared channel
        cmd += [
            f"-DSHIM_CHANNEL_VR={slave.CHANNEL_VR}u",
            f"-DSHIM_CHANNEL_MAGIC={slave.CHANNEL_MAGIC}u",
            f"-DSHIM_CHANNEL_SLOTS={slave.CHANNEL_SLOTS}",
        ]
    cmd += [
        "-o",
        str(lib),
        str(src),
        "-ldl",
        "-lpthread",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the status front failed:\n{' '.join(cmd)}\n{proc.stderr}")
    if proc.stderr.strip():
        print(proc.stderr, file=sys.stderr)
    return lib


def _rewrite_zip(fmu: Path, replace: dict[str, bytes]) -> None:
    """Rewrite ``fmu`` with entries replaced/added from ``replace`` (compressed)."""
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename in replace:
                continue
            zout.writestr(item.filename, zin.read(item.filename), zipfile.ZIP_DEFLATED)
        for name, payload in replace.items():
            zout.writestr(name, payload, zipfile.ZIP_DEFLATED)
    os.replace(tmp, fmu)


def install_status_front(fmu: Path, front: Path, model_identifier: str = MODEL_IDENTIFIER) -> None:
    """pythonfmu's Linux library becomes <id>_pythonfmu.so, the front takes its place."""
    name = f"binaries/linux64/{model_identifier}.so"
    with zipfile.ZipFile(fmu) as z:
        inner = z.read(name)
    _rewrite_zip(fmu, {name: front.read_bytes(), f"binaries/linux64/{model_identifier}_pythonfmu.so": inner})


def check_model_description(fmu: Path) -> list[str]:
    """This project's own checks of modelDescription.xml (beyond fmpy's validation)."""
    slave = _slave_module()
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
        names = set(z.namelist())
    problems = []
    if root.get("modelName") != MODEL_IDENTIFIER:
        problems.append(f"modelName is {root.get('modelName')!r}")
    cs = root.find("CoSimulation")
    if cs is None or cs.get("modelIdentifier") != MODEL_IDENTIFIER:
        problems.append("no CoSimulation element with modelIdentifier " + MODEL_IDENTIFIER)
    else:
        for flag, value in REQUIRED_FLAGS.items():
            if cs.get(flag) != value:
                problems.append(f"CoSimulation {flag} is {cs.get(flag)!r}, not {value!r}")
    if root.find("UnitDefinitions") is None:
        problems.append("no UnitDefinitions")
    if root.find("ModelStructure/InitialUnknowns") is None:
        problems.append("no ModelStructure/InitialUnknowns")
    declared = {}
    for sv in root.iter("ScalarVariable"):
        declared[sv.get("name")] = sv
        if not sv.get("description"):
            problems.append(f"variable {sv.get('name')} has no description")
        real = sv.find("Real")
        if real is not None and not real.get("unit"):
            problems.append(f"variable {sv.get('name')} has no unit")
    expected = list(slave.PARAMETERS) + list(slave.INPUTS) + list(slave.OUTPUTS)
    missing = [n for n in expected if n not in declared]
    if missing:
        problems.append(f"variables missing: {missing}")
    for needed in (
        f"binaries/linux64/{MODEL_IDENTIFIER}.so",
        f"resources/{slave.PACKAGE_DIR}/__init__.py",
        f"resources/{slave.PACKAGE_DIR}/fmu_adapter.py",
        f"resources/{slave.DATA_DIR}/{slave.BUILD_INFO}",
        f"resources/{SCRIPT.name}",
    ):
        if needed not in names:
            problems.append(f"{needed} is missing from the FMU")
    return problems


def build(dest: str | os.PathLike = ROOT / "dist", status_front: bool = True, verbose: bool = True) -> Path:
    """Build the FMU into ``dest`` (a folder, or a file name ending in .fmu); return its path."""
    import pythonfmu
    from fmpy.validation import validate_fmu
    from pythonfmu import FmuBuilder

    t0 = time.perf_counter()
    if pythonfmu.__version__ != PYTHONFMU_VERSION:
        print(
            f"warning: built for pythonfmu {PYTHONFMU_VERSION}, found {pythonfmu.__version__}",
            file=sys.stderr,
        )
    dest = Path(dest)
    target = dest if dest.suffix == ".fmu" else dest / f"{MODEL_IDENTIFIER}.fmu"
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="airfoil_fmu_build_") as tmp:
        tmp = Path(tmp)
        front = None
        if status_front:
            front = compile_status_front(tmp)
        stage = tmp / "stage"
        stage.mkdir()
        info = stage_resources(stage, status_front=front is not None)
        slave = _slave_module()
        out = FmuBuilder.build_FMU(
            SCRIPT,
            dest=tmp / "out",
            project_files=[stage / slave.PACKAGE_DIR, stage / slave.DATA_DIR],
            needsExecutionTool=True,
            canHandleVariableCommunicationStepSize=True,
            canGetAndSetFMUstate=True,
            canSerializeFMUstate=True,
        )
        out = Path(out)
        if front is not None:
            install_status_front(out, front)
        problems = check_model_description(out) + validate_fmu(str(out))
        if problems:
            raise RuntimeError("the FMU is not valid:\n  " + "\n  ".join(problems))
        tmp_target = target.with_name(target.name + ".part")
        shutil.copyfile(out, tmp_target)
        os.replace(tmp_target, target)
    if verbose:
        print(
            f"wrote {target} ({target.stat().st_size / 1024:.0f} KiB) in "
            f"{time.perf_counter() - t0:.1f} s: U_L = {info['U_flutter']:.10g}, "
            f"default U = {info['U_default']:.10g}, status front "
            f"{'on' if front is not None else 'OFF'}; validate_fmu: no problem"
        )
    return target


CONTROLLER_SCRIPT = SRC / "pitch_controller_fmu.py"
CONTROLLER_IDENTIFIER = "PitchController"


def build_controller(dest: str | os.PathLike = ROOT / "dist", verbose: bool = True) -> Path:
    """Build ``PitchController.fmu`` (PD structural feedback, airfoil_rom bundled) into ``dest``."""
    import importlib.util

    from fmpy.validation import validate_fmu
    from pythonfmu import FmuBuilder

    dest = Path(dest)
    target = dest if dest.suffix == ".fmu" else dest / f"{CONTROLLER_IDENTIFIER}.fmu"
    target.parent.mkdir(parents=True, exist_ok=True)
    spec = importlib.util.spec_from_file_location("pitch_controller_fmu", CONTROLLER_SCRIPT)
    slave = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(slave)
    with tempfile.TemporaryDirectory(prefix="controller_fmu_build_") as tmp:
        tmp = Path(tmp)
        front = compile_status_front(tmp, model_identifier=CONTROLLER_IDENTIFIER, slave=slave)
        stage = tmp / "stage"
        shutil.copytree(PACKAGE, stage / "airfoil_rom", ignore=shutil.ignore_patterns("__pycache__"))
        out = Path(
            FmuBuilder.build_FMU(
                CONTROLLER_SCRIPT,
                dest=tmp / "out",
                project_files=[stage / "airfoil_rom"],
                needsExecutionTool=True,
                canHandleVariableCommunicationStepSize=True,
            )
        )
        install_status_front(out, front, CONTROLLER_IDENTIFIER)
        problems = validate_fmu(str(out))
        if problems:
            raise RuntimeError("the controller FMU is not valid:\n  " + "\n  ".join(problems))
        shutil.copyfile(out, target.with_name(target.name + ".part"))
        os.replace(target.with_name(target.name + ".part"), target)
    if verbose:
        print(f"wrote {target} ({target.stat().st_size / 1024:.0f} KiB); validate_fmu: no problem")
    return target


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--dest", default=str(ROOT / "dist"), help="output folder or .fmu file name (default: dist/)"
    )
    p.add_argument(
        "--no-status-front",
        action="store_true",
        help="ship pythonfmu's binary alone (errors then surface as fmi2Discard or fmi2Fatal, not fmi2Error)",
    )
    p.add_argument("--no-controller", action="store_true", help="do not build PitchController.fmu")
    args = p.parse_args(argv)
    build(args.dest, status_front=not args.no_status_front)
    if not args.no_controller:
        dest = Path(args.dest)
        build_controller(dest.parent if dest.suffix == ".fmu" else dest)
    return 0


if __name__ == "__main__":
    sys.exit(main())
