/* SignalSource: a tiny FMI 2.0 co-simulation FMU with one output
 *
 *   y(t) = offset + amplitude * ramp(t) + sine_amplitude * sin(2 pi sine_frequency (t - t_start)) [t >= t_start]
 *   ramp(t) = clamp((t - t_start) / t_ramp, 0, 1)   (a step at t_start when t_ramp = 0)
 *
 * the second FMU of examples/system_simulation.py (a pump's flow ramp, a coil's field, a field
 * angle). Built there with the C compiler against FMPy's FMI 2.0 headers; the model description
 * is written by that script. Value references: y 0, offset 1, amplitude 2, t_start 3,
 * t_ramp 4, sine_amplitude 5, sine_frequency 6.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define NVARS 7

typedef struct {
    double x[NVARS];
    double time;
    fmi2CallbackFunctions cb;
    char *name;
} Source;

static double output(const Source *s) {
    const double *p = s->x;
    double t = s->time - p[3], r;
    if (t < 0) r = 0.0;
    else if (p[4] <= 0) r = 1.0;
    else r = t < p[4] ? t / p[4] : 1.0;
    double y = p[1] + p[2] * r;
    if (t >= 0) y += p[5] * sin(2.0 * 3.14159265358979323846 * p[6] * t);
    return y;
}

static void log_error(Source *s, const char *msg) {
    if (s && s->cb.logger) s->cb.logger(s->cb.componentEnvironment, s->name, fmi2Error, "logStatusError", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, "{8c4e810f-3df3-4a00-8276-176fa3c9f000}") != 0) return NULL;
    Source *s = calloc(1, sizeof(Source));
    if (!s) return NULL;
    if (cb) s->cb = *cb;
    s->name = strdup(name ? name : "source");
    /* offset 0, amplitude 1, t_start 0, t_ramp 0, no sine */
    s->x[2] = 1.0;
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Source *s = c;
    if (!s) return;
    free(s->name);
    free(s);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Source *)c)->time = start;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Source *s = c;
    memset(s->x, 0, sizeof s->x);
    s->x[2] = 1.0;
    s->time = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Source *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS) { log_error(s, "unknown value reference"); return fmi2Error; }
        value[i] = vr[i] == 0 ? output(s) : s->x[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Source *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0 || vr[i] >= NVARS) { log_error(s, "y is an output; unknown or read-only value reference"); return fmi2Error; }
        s->x[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    (void)no_prior;
    Source *s = c;
    s->time = t + h;
    return fmi2OK;
}

/* Not supported: nothing of these is declared in the model description. */
#define UNSUPPORTED(c) do { log_error((Source *)(c), "not supported"); return fmi2Error; } while (0)
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { (void)vr; (void)v; if (n) UNSUPPORTED(c); return fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { (void)vr; (void)v; if (n) UNSUPPORTED(c); return fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { (void)vr; (void)v; if (n) UNSUPPORTED(c); return fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { (void)vr; (void)v; if (n) UNSUPPORTED(c); return fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { (void)vr; (void)v; if (n) UNSUPPORTED(c); return fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { (void)vr; (void)v; if (n) UNSUPPORTED(c); return fmi2OK; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)st; UNSUPPORTED(c); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { (void)st; UNSUPPORTED(c); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)st; UNSUPPORTED(c); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n) { (void)st; (void)n; UNSUPPORTED(c); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n) { (void)st; (void)b; (void)n; UNSUPPORTED(c); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *st) { (void)b; (void)n; (void)st; UNSUPPORTED(c); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    UNSUPPORTED(c);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    UNSUPPORTED(c);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v;
    UNSUPPORTED(c);
}
fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED(c); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)k; (void)v; UNSUPPORTED(c); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)k; (void)v; UNSUPPORTED(c); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)k; (void)v; UNSUPPORTED(c); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)k; (void)v; UNSUPPORTED(c); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)k; (void)v; UNSUPPORTED(c); }
