/* The co-simulation loop of benchmarks/bench_master.py written in C: the same FMI 2.0 calls on the same two
 * instances as the master makes (controller, then plant, Gauss-Seidel), without Python in between. Its time
 * per step is what the FMUs' calls themselves cost; the master's time beyond it is the master's own.
 *
 * Per step k: keep the plant's first n outputs (q) as row k; pass all of them (q, q') to the controller's
 * inputs; set, step and get the controller; on the last row stop there (the sampled controller steps once
 * more, the plant does not); pass the controller's first n outputs (tau) to the plant; set, step and get it.
 */
#include <stddef.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#if defined(__GNUC__)
#define DRB_EXPORT __attribute__((visibility("default")))
#else
#define DRB_EXPORT
#endif

typedef struct {
    fmi2SetRealTYPE *set_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2Component instance;
    const fmi2ValueReference *in_vr; /* the inputs set each step, in_vr[0..n_in) */
    size_t n_in;
    const fmi2ValueReference *out_vr; /* the outputs got each step */
    size_t n_out;
    double *in;
    double *out;
} drb_fmu;

/* Steps [0, n_steps] as described above; q: (n_steps + 1) x n. Returns the first failing status, else 0. */
DRB_EXPORT int drb_loop(const drb_fmu *c, const drb_fmu *p, size_t n, size_t n_steps, double h, double *q)
{
    size_t k;
    for (k = 0; k <= n_steps; k++) {
        double t = (double)k * h;
        memcpy(q + k * n, p->out, n * sizeof(double));
        memcpy(c->in, p->out, c->n_in * sizeof(double));
        if (c->set_real(c->instance, c->in_vr, c->n_in, c->in) > fmi2Warning) return 1;
        if (c->do_step(c->instance, t, h, fmi2True) > fmi2Warning) return 2;
        if (c->get_real(c->instance, c->out_vr, c->n_out, c->out) > fmi2Warning) return 3;
        if (k == n_steps) break;
        memcpy(p->in, c->out, p->n_in * sizeof(double));
        if (p->set_real(p->instance, p->in_vr, p->n_in, p->in) > fmi2Warning) return 4;
        if (p->do_step(p->instance, t, h, fmi2True) > fmi2Warning) return 5;
        if (p->get_real(p->instance, p->out_vr, p->n_out, p->out) > fmi2Warning) return 6;
    }
    return 0;
}
