/* Rigid-body dynamics of a standard-DH revolute chain (paper eqs. 3-4): recursive Newton-Euler inverse
 * dynamics, the mass matrix by the composite-rigid-body algorithm, forward dynamics by Cholesky. All link
 * quantities are expressed in the link's own frame i, whose origin o_i lies on joint axis i+1. Every
 * function evaluates the configuration's trigonometry once (drc_trig) and shares it between its passes.
 *
 * Forward dynamics is CRBA + Newton-Euler + Cholesky, not the articulated-body algorithm: for the PUMA 560
 * an ABA written the same way (these frames, plane rotations, drc_trig) executed 14.0k instructions and
 * took 0.84 us per evaluation against 9.7k and 0.61 us here (gcc 12 -O2, callgrind; fastest of 500 timed
 * blocks), and Model Exchange needs M itself for the joints that static friction holds. */
#include <math.h>
#include <stddef.h>

#include "dynamics.h"
#include "linalg.h"

double drc_viscous(const drc_link *L, double qd) { return L->B * L->G * L->G * qd; }

double drc_coulomb(const drc_link *L, int dir)
{
    return fabs(L->G) * (dir > 0 ? L->Tc_pos : (dir < 0 ? L->Tc_neg : 0.0));
}

double drc_friction(const drc_link *L, double qd, double v)
{
    return drc_viscous(L, qd) + drc_coulomb(L, v > 0.0 ? 1 : (v < 0.0 ? -1 : 0));
}

void drc_rnea_trig(const drc_robot *rb, const drc_trig *t, const double *qd, const double *qdd,
                   const drc_model_opts *opts, double *tau)
{
    const int n = rb->n;
    double F[DRC_N_JOINTS][3], N[DRC_N_JOINTS][3]; /* net force at the COM and net moment about it */
    double w[3] = {0.0, 0.0, 0.0}, wd[3] = {0.0, 0.0, 0.0}, vd[3];
    double f[3] = {0.0, 0.0, 0.0}, nm[3] = {0.0, 0.0, 0.0}; /* wrench link i+1 takes from link i */
    int i, k;

    /* A base acceleration of -g stands in for gravity acting on every link. */
    for (k = 0; k < 3; ++k) vd[k] = opts->gravity ? -rb->gravity[k] : 0.0;

    for (i = 0; i < n; ++i) { /* outward: velocities and accelerations, frame i */
        const drc_link *L = &rb->link[i];
        const double ps[3] = {L->a, L->d * t->sa[i], L->d * t->ca[i]}; /* o_i - o_{i-1} */
        double s[3], u[3], c[3], Iw[3];
        /* wd_i = R_i^T (wd_{i-1} + z0 qdd_i + w_{i-1} x z0 qd_i), with w x z0 = (w_y, -w_x, 0) */
        s[0] = wd[0] + w[1] * qd[i];
        s[1] = wd[1] - w[0] * qd[i];
        s[2] = wd[2] + (qdd ? qdd[i] : 0.0);
        drc_to_child(t, i, s, wd);
        /* w_i = R_i^T (w_{i-1} + z0 qd_i) */
        w[2] += qd[i];
        drc_to_child(t, i, w, w);
        /* vd_i = R_i^T vd_{i-1} + wd_i x p*_i + w_i x (w_i x p*_i) */
        drc_to_child(t, i, vd, vd);
        drc_cross3(wd, ps, u);
        drc_cross3(w, ps, c);
        drc_cross3(w, c, s);
        for (k = 0; k < 3; ++k) vd[k] += u[k] + s[k];
        /* COM acceleration vd_i + wd_i x r_i + w_i x (w_i x r_i); Newton and Euler equations. */
        drc_cross3(wd, L->r, u);
        drc_cross3(w, L->r, c);
        drc_cross3(w, c, s);
        for (k = 0; k < 3; ++k) F[i][k] = L->m * (vd[k] + u[k] + s[k]);
        drc_mat3_vec(L->I, w, Iw);
        drc_cross3(w, Iw, c);
        drc_mat3_vec(L->I, wd, u);
        for (k = 0; k < 3; ++k) N[i][k] = u[k] + c[k];
    }

    for (i = n - 1; i >= 0; --i) { /* inward: wrench on link i about o_{i-1}, frame i */
        const drc_link *L = &rb->link[i];
        const double ps[3] = {L->a, L->d * t->sa[i], L->d * t->ca[i]};
        double fo[3] = {0.0, 0.0, 0.0}, no[3] = {0.0, 0.0, 0.0}, c[3], e[3];
        if (i + 1 < n) { /* the child's wrench, rotated into frame i */
            drc_to_parent(t, i + 1, f, fo);
            drc_to_parent(t, i + 1, nm, no);
        }
        /* n_i = R_{i+1} n_{i+1} + p*_i x (R_{i+1} f_{i+1}) + (p*_i + r_i) x F_i + N_i;
         * f_i = R_{i+1} f_{i+1} + F_i */
        drc_cross3(ps, fo, e);
        for (k = 0; k < 3; ++k) c[k] = ps[k] + L->r[k];
        drc_cross3(c, F[i], c);
        for (k = 0; k < 3; ++k) {
            nm[k] = no[k] + e[k] + c[k] + N[i][k];
            f[k] = fo[k] + F[i][k];
        }
        /* tau_i = n_i . z_{i-1}, with z_{i-1} = R_i^T z0 = (0, sin alpha, cos alpha) in frame i */
        tau[i] = nm[1] * t->sa[i] + nm[2] * t->ca[i];
        if (opts->armature && qdd) tau[i] += L->Jm * L->G * L->G * qdd[i];
        if (opts->friction) tau[i] += drc_friction(L, qd[i], qd[i]);
    }
}

void drc_rnea(const drc_robot *rb, const double *q, const double *qd, const double *qdd,
              const drc_model_opts *opts, double *tau)
{
    drc_trig t;
    drc_trig_init(rb, q, &t);
    drc_rnea_trig(rb, &t, qd, qdd, opts, tau);
}

void drc_bias(const drc_robot *rb, const double *q, const double *qd, const drc_model_opts *opts, double *f)
{
    drc_trig t;
    drc_trig_init(rb, q, &t);
    drc_rnea_trig(rb, &t, qd, NULL, opts, f);
}

/* ---- composite-rigid-body algorithm ---- */

/* A rigid body's inertia about a reference point O: mass m, first moment h = m c (c the centre of mass
 * from O) and the symmetric rotational inertia J about O, stored xx, yy, zz, xy, yz, xz. */
typedef struct {
    double m, h[3], J[6];
} body;

enum { XX, YY, ZZ, XY, YZ, XZ };

/* J <- G J G^T for the plane rotation G by (c, s) in axes (a, b): G_aa = G_bb = c, G_ba = -G_ab = s.
 * A, B: the diagonal entries a, b of J; E: its (a, b) entry; P, Q: its (a, k), (b, k) entries, k the third axis. */
static void rotate_sym(double *A, double *B, double *E, double *P, double *Q, double c, double s)
{
    const double cc = c * c, ss = s * s, cs = c * s, a = *A, b = *B, e = *E, p = *P, q = *Q;
    *A = cc * a - 2.0 * cs * e + ss * b;
    *B = ss * a + 2.0 * cs * e + cc * b;
    *E = cs * (a - b) + (cc - ss) * e;
    *P = c * p - s * q;
    *Q = s * p + c * q;
}

/* Link i in frame i about o_i: J = I_com + m (|r|^2 1 - r r^T) (parallel axes). */
static void link_body(const drc_link *L, body *b)
{
    const double *r = L->r, m = L->m, rr = drc_dot3(r, r);
    int k;
    b->m = m;
    for (k = 0; k < 3; ++k) b->h[k] = m * r[k];
    b->J[XX] = L->I[0] + m * (rr - r[0] * r[0]);
    b->J[YY] = L->I[4] + m * (rr - r[1] * r[1]);
    b->J[ZZ] = L->I[8] + m * (rr - r[2] * r[2]);
    b->J[XY] = L->I[1] - m * r[0] * r[1];
    b->J[YZ] = L->I[5] - m * r[1] * r[2];
    b->J[XZ] = L->I[2] - m * r[0] * r[2];
}

/* Add body b, given in frame i about o_i, to `to`, given in frame i-1 about o_{i-1}: rotate b by
 * R_i = Rz(q_i) Rx(alpha_i), then move its reference point by p = o_i - o_{i-1} (frame i-1):
 * J += (2 h.p + m p.p) 1 - (h p^T + p h^T) - m p p^T with the rotated h, then h += m p. */
static void add_to_parent(const drc_robot *rb, const drc_trig *t, int i, body b, body *to)
{
    double *J = b.J, p[3], hp2mpp;
    int k;
    rotate_sym(&J[YY], &J[ZZ], &J[YZ], &J[XY], &J[XZ], t->ca[i], t->sa[i]);
    rotate_sym(&J[XX], &J[YY], &J[XY], &J[XZ], &J[YZ], t->cq[i], t->sq[i]);
    drc_to_parent(t, i, b.h, b.h);
    p[0] = rb->link[i].a * t->cq[i];
    p[1] = rb->link[i].a * t->sq[i];
    p[2] = rb->link[i].d;
    hp2mpp = 2.0 * drc_dot3(b.h, p) + b.m * drc_dot3(p, p);
    to->J[XX] += J[XX] + hp2mpp - (2.0 * b.h[0] + b.m * p[0]) * p[0];
    to->J[YY] += J[YY] + hp2mpp - (2.0 * b.h[1] + b.m * p[1]) * p[1];
    to->J[ZZ] += J[ZZ] + hp2mpp - (2.0 * b.h[2] + b.m * p[2]) * p[2];
    to->J[XY] += J[XY] - (b.h[0] * p[1] + p[0] * b.h[1]) - b.m * p[0] * p[1];
    to->J[YZ] += J[YZ] - (b.h[1] * p[2] + p[1] * b.h[2]) - b.m * p[1] * p[2];
    to->J[XZ] += J[XZ] - (b.h[0] * p[2] + p[0] * b.h[2]) - b.m * p[0] * p[2];
    for (k = 0; k < 3; ++k) to->h[k] += b.h[k] + b.m * p[k];
    to->m += b.m;
}

/* M_ji = S_j^T C_i S_i (j <= i) with C_i the composite body of links i..n-1 and S_i joint i's unit motion.
 * The momentum of C_i turning about axis i is carried inward as a wrench (moment about o_{j-1} . axis j). */
static void crba(const drc_robot *rb, const drc_trig *t, int armature, double *M)
{
    const int n = rb->n;
    body C[DRC_N_JOINTS];
    int i, j, k;
    for (i = 0; i < n; ++i) link_body(&rb->link[i], &C[i]);
    for (i = n - 1; i > 0; --i) add_to_parent(rb, t, i, C[i], &C[i - 1]);
    for (i = 0; i < n; ++i) {
        const drc_link *L = &rb->link[i];
        const double *J = C[i].J;
        /* S_i in frame i about o_i: w = z_{i-1} = (0, sa, ca), v = w x (o_i - o_{i-1}) = (0, a ca, -a sa) */
        const double u[3] = {0.0, t->sa[i], t->ca[i]}, v[3] = {0.0, L->a * t->ca[i], -L->a * t->sa[i]};
        double nm[3], f[3], e[3];
        /* momentum of C_i: moment J w + h x v about o_i, force m v + w x h */
        drc_cross3(C[i].h, v, e);
        nm[0] = J[XY] * u[1] + J[XZ] * u[2] + e[0];
        nm[1] = J[YY] * u[1] + J[YZ] * u[2] + e[1];
        nm[2] = J[YZ] * u[1] + J[ZZ] * u[2] + e[2];
        drc_cross3(u, C[i].h, e);
        for (k = 0; k < 3; ++k) f[k] = C[i].m * v[k] + e[k];
        for (j = i; j >= 0; --j) {
            const double ps[3] = {rb->link[j].a, rb->link[j].d * t->sa[j], rb->link[j].d * t->ca[j]};
            drc_cross3(ps, f, e); /* the moment about o_{j-1}, on joint axis j */
            for (k = 0; k < 3; ++k) nm[k] += e[k];
            M[j * n + i] = M[i * n + j] = nm[1] * t->sa[j] + nm[2] * t->ca[j];
            if (j > 0) {
                drc_to_parent(t, j, nm, nm);
                drc_to_parent(t, j, f, f);
            }
        }
        if (armature) M[i * n + i] += L->Jm * L->G * L->G;
    }
}

void drc_mass_matrix(const drc_robot *rb, const double *q, const drc_model_opts *opts, double *M)
{
    drc_trig t;
    drc_trig_init(rb, q, &t);
    crba(rb, &t, opts->armature, M);
}

void drc_mass_matrix_bias(const drc_robot *rb, const double *q, const double *qd, const drc_model_opts *opts,
                          double *M, double *f)
{
    drc_trig t;
    drc_trig_init(rb, q, &t);
    crba(rb, &t, opts->armature, M);
    drc_rnea_trig(rb, &t, qd, NULL, opts, f);
}

int drc_forward_dynamics(const drc_robot *rb, const double *q, const double *qd, const double *tau,
                         const drc_model_opts *opts, double *qdd)
{
    const int n = rb->n;
    double M[DRC_N_JOINTS * DRC_N_JOINTS], f[DRC_N_JOINTS];
    int i;
    drc_mass_matrix_bias(rb, q, qd, opts, M, f);
    if (drc_cholesky(n, M) != 0) return -1;
    for (i = 0; i < n; ++i) f[i] = tau[i] - f[i];
    drc_cholesky_solve(n, M, f, qdd);
    return 0;
}
