/* FMI-version-independent model instance: variable access by value reference, parameter checks, the
 * sampling logic of the controller, the plant's integration, start/reset.
 *
 * A drm_model is plain data without pointers (the robot is the constant DRC_ROBOT compiled into the
 * binary), so copying its drm_size() bytes copies the complete instance state: that is how an FMI layer
 * saves, restores and serializes FMU states. Every drm_model begins with a drm_common.
 *
 * Functions that can fail return 0 on success and -1 on error, with a message naming the offending
 * variable written to msg (at most DRM_MSG_LEN bytes including the terminating NUL).
 *
 * Each model kind states its features in its header (model/controller.h, model/plant.h), which defines
 * them before it includes this one: DRM_HAS_MODEL_EXCHANGE (0 or 1) and, for a model with Model Exchange,
 * DRM_N_STATES, DRM_N_EVENT_INDICATORS and DRM_MAX_EVENT_INDICATORS (a constant bound of the latter).
 * The Model Exchange hooks are declared only where the including file has a kind with Model Exchange;
 * code that includes no kind header sees none.
 */
#ifndef DRM_MODEL_H
#define DRM_MODEL_H

#include <stddef.h>

#define DRM_MSG_LEN 256

typedef enum { DRM_REAL, DRM_INTEGER, DRM_BOOLEAN } drm_type; /* an Enumeration is an Integer */
typedef enum { DRM_PARAMETER, DRM_INPUT, DRM_OUTPUT, DRM_LOCAL } drm_causality;

/* One row of the variable table generated from the interface tables (fmu_vars.c): row index = value reference. */
typedef struct {
    const char *name;         /* FMI name, e.g. "q[2]" */
    drm_type type;
    drm_causality causality;
    size_t offset;            /* of the double (Real) or int (Integer, Boolean) inside the drm_model */
    double start;
    double lo, hi;            /* valid range (Real, Integer); -HUGE_VAL / HUGE_VAL when open */
    int lo_open;              /* 1: the value must be > lo rather than >= lo */
} drm_var;

typedef struct {
    const char *model_identifier;
    const char *guid;
    unsigned n_vars;
} drm_info;

extern const drm_info DRM_INFO;  /* generated */
extern const drm_var DRM_VARS[]; /* generated, DRM_INFO.n_vars rows */

typedef enum { DRM_CONFIG, DRM_INIT, DRM_RUN } drm_phase; /* before, in, after initialization */

typedef struct {
    drm_phase phase;
    int model_exchange;       /* the instance is used through Model Exchange (else Co-Simulation) */
    int dirty;                /* a variable was set since the derived values were last updated */
    int event_mode;           /* Model Exchange: in Event Mode (discrete modes may change), else frozen */
    double t0, time;          /* start time, current time [s] */
} drm_common;

typedef struct drm_model drm_model; /* complete type: model/controller.h or model/plant.h */

size_t drm_size(void);

/* Start values from the variable table, phase DRM_CONFIG, time 0: a fresh instance (and a reset). */
void drm_init(drm_model *m, int model_exchange);
int drm_setup(drm_model *m, double start_time, char *msg);
void drm_enter_init(drm_model *m);
/* Checks all parameters and inputs and computes the initial outputs (for the controller: sample 0). */
int drm_exit_init(drm_model *m, char *msg);
double drm_time(const drm_model *m);

/* Values by value reference. Setting checks the value (finite, within the declared range) and the
 * phase (parameters are fixed after initialization, outputs are never set). */
int drm_get_real(drm_model *m, unsigned vr, double *value, char *msg);
int drm_set_real(drm_model *m, unsigned vr, double value, char *msg);
int drm_get_integer(drm_model *m, unsigned vr, int *value, char *msg);
int drm_set_integer(drm_model *m, unsigned vr, long long value, char *msg); /* FMI 3.0 sets Int64 */
int drm_get_boolean(drm_model *m, unsigned vr, int *value, char *msg);
int drm_set_boolean(drm_model *m, unsigned vr, int value, char *msg);

/* Co-Simulation step over [t, t + h); t must be the model's current time. Returns 1 if the step
 * computed a controller sample, 2 if it did and msg holds a note to log at OK status, 0 if it computed
 * none, -1 on error (the model is then unchanged). */
int drm_do_step(drm_model *m, double t, double h, char *msg);

#if defined(DRM_HAS_MODEL_EXCHANGE) && DRM_HAS_MODEL_EXCHANGE
/* Model Exchange: continuous states x and their derivatives (drm_n_states() = DRM_N_STATES of them). */
int drm_n_states(void);
int drm_set_time(drm_model *m, double t, char *msg);
int drm_get_states(drm_model *m, double *x, char *msg);
int drm_set_states(drm_model *m, const double *x, char *msg);
int drm_get_derivatives(drm_model *m, double *dx, char *msg);
/* Event Mode (on = 1) or Continuous-Time Mode (on = 0) of Model Exchange. */
void drm_set_event_mode(drm_model *m, int on);
/* Event indicators (drm_n_event_indicators() = DRM_N_EVENT_INDICATORS of them). */
int drm_n_event_indicators(void);
int drm_get_event_indicators(drm_model *m, double *z, char *msg);
/* At an event (fmi2NewDiscreteStates, fmi3UpdateDiscreteStates): update the discrete modes; *restart = 1
 * if a continuous state or a mode (so the right-hand side) changed since Event Mode began or since the
 * last call: the importer must restart its integrator. */
int drm_event_update(drm_model *m, int *restart, char *msg);
/* After an integrator step (fmi2CompletedIntegratorStep): *enter_event = 1 if the modes no longer fit the
 * state. */
int drm_step_completed(drm_model *m, int *enter_event, char *msg);
#endif

/* ---- implemented by each model kind (controller.c, plant.c), used by model.c ---- */

void drm_kind_init(drm_model *m);                 /* values that are not variables */
int drm_kind_exit_init(drm_model *m, char *msg);
int drm_kind_update(drm_model *m, char *msg);     /* derived values after a variable was set */
int drm_refresh(drm_model *m, char *msg);         /* drm_kind_update if anything changed since the last */
/* 0 if err is NULL, else -1 with the message err copied to msg (the core's checks return NULL or a message). */
int drm_check(const char *err, char *msg);

#endif /* DRM_MODEL_H */
