/* Rigid-body dynamics of a serial revolute DH chain (paper eq. 3): M(q) q'' + f(q, q') = tau, with
 * f = Coriolis/centrifugal + gravity + friction and the motor armature Jm*G^2 in M. */
#ifndef DRC_DYNAMICS_H
#define DRC_DYNAMICS_H

#include "kinematics.h"
#include "robot.h"

/* Switchable model terms, each 0 (off) or 1 (on). */
typedef struct {
    int gravity;  /* gravity from rb->gravity */
    int friction; /* viscous B*G^2*qd + Coulomb |G|*Tc by sign(qd) (0 at qd == 0) */
    int armature; /* link-side motor inertia Jm*G^2 on the diagonal of M */
} drc_model_opts;

/* Link-side viscous friction B G^2 qd, and the link-side Coulomb friction |G| Tc_pos when slipping in the
 * positive direction (dir > 0), |G| Tc_neg in the negative (dir < 0), 0 for dir == 0. */
double drc_viscous(const drc_link *L, double qd);
double drc_coulomb(const drc_link *L, int dir);
/* Link-side friction torque: viscous B G^2 qd + Coulomb |G| Tc by the sign of v (0 at v == 0); v = qd in the
 * model f(q, qd), the commanded velocity in a controller compensating by it. */
double drc_friction(const drc_link *L, double qd, double v);

/* Inverse dynamics by recursive Newton-Euler: tau = M(q) qdd + f(q, qd). */
void drc_rnea(const drc_robot *rb, const double *q, const double *qd, const double *qdd,
              const drc_model_opts *opts, double *tau);
/* The same at the configuration of t (drc_trig_init); qdd NULL stands for q'' = 0, i.e. tau = f(q, qd). */
void drc_rnea_trig(const drc_robot *rb, const drc_trig *t, const double *qd, const double *qdd,
                   const drc_model_opts *opts, double *tau);

/* f(q, qd) = rnea(q, qd, 0): Coriolis/centrifugal + gravity + friction, as enabled. */
void drc_bias(const drc_robot *rb, const double *q, const double *qd, const drc_model_opts *opts, double *f);

/* Joint-space inertia matrix M(q) (n x n row-major, exactly symmetric), armature included if opts->armature. */
void drc_mass_matrix(const drc_robot *rb, const double *q, const drc_model_opts *opts, double *M);

/* M(q) and f(q, qd) from one evaluation of the configuration's trigonometry. */
void drc_mass_matrix_bias(const drc_robot *rb, const double *q, const double *qd, const drc_model_opts *opts,
                          double *M, double *f);

/* q'' = M^-1 (tau - f(q, qd)) by Cholesky. Returns 0, or -1 if M is not positive definite. */
int drc_forward_dynamics(const drc_robot *rb, const double *q, const double *qd, const double *tau,
                         const drc_model_opts *opts, double *qdd);

#endif /* DRC_DYNAMICS_H */
