/* Sampled Cartesian control: a* of eq. (6), the speed constraint (eqs. 37-38), the damping of eq. (28),
 * RAC / DARAC / DRRAC / VRRAC from one SVD (eqs. 6, 12, 24-26; VRRAC: drrac_ctrl/laws.py) and computed
 * torque (eq. 4). */
#include <float.h>
#include <math.h>
#include <stddef.h>

#include "control.h"
#include "kinematics.h"
#include "linalg.h"

void drc_quat_to_rot(const double quat[4], double R[9])
{
    /* Scale by the largest entry first so that the norm cannot overflow. */
    double big = 0.0, w, x, y, z, s;
    int i;
    for (i = 0; i < 4; ++i)
        if (fabs(quat[i]) > big) big = fabs(quat[i]);
    w = quat[0] / big; x = quat[1] / big; y = quat[2] / big; z = quat[3] / big;
    s = sqrt(w * w + x * x + y * y + z * z);
    w /= s; x /= s; y /= s; z /= s;
    R[0] = 1.0 - 2.0 * (y * y + z * z); R[1] = 2.0 * (x * y - w * z); R[2] = 2.0 * (x * z + w * y);
    R[3] = 2.0 * (x * y + w * z); R[4] = 1.0 - 2.0 * (x * x + z * z); R[5] = 2.0 * (y * z - w * x);
    R[6] = 2.0 * (x * z - w * y); R[7] = 2.0 * (y * z + w * x); R[8] = 1.0 - 2.0 * (x * x + y * y);
}

/* Quaternion [w, x, y, z] of a rotation matrix, w >= 0 (Shepperd: pivot on the largest of the trace
 * and the diagonal, so no division by a small number). */
static void rot_to_quat(const double R[9], double qt[4])
{
    const double tr = R[0] + R[4] + R[8];
    double t;
    int i;
    if (tr >= R[0] && tr >= R[4] && tr >= R[8]) {
        t = 2.0 * sqrt(1.0 + tr);
        qt[0] = 0.25 * t; qt[1] = (R[7] - R[5]) / t; qt[2] = (R[2] - R[6]) / t; qt[3] = (R[3] - R[1]) / t;
    } else if (R[0] >= R[4] && R[0] >= R[8]) {
        t = 2.0 * sqrt(1.0 + R[0] - R[4] - R[8]);
        qt[0] = (R[7] - R[5]) / t; qt[1] = 0.25 * t; qt[2] = (R[1] + R[3]) / t; qt[3] = (R[2] + R[6]) / t;
    } else if (R[4] >= R[8]) {
        t = 2.0 * sqrt(1.0 - R[0] + R[4] - R[8]);
        qt[0] = (R[2] - R[6]) / t; qt[1] = (R[1] + R[3]) / t; qt[2] = 0.25 * t; qt[3] = (R[5] + R[7]) / t;
    } else {
        t = 2.0 * sqrt(1.0 - R[0] - R[4] + R[8]);
        qt[0] = (R[3] - R[1]) / t; qt[1] = (R[2] + R[6]) / t; qt[2] = (R[5] + R[7]) / t; qt[3] = 0.25 * t;
    }
    t = sqrt(qt[0] * qt[0] + qt[1] * qt[1] + qt[2] * qt[2] + qt[3] * qt[3]);
    if (qt[0] < 0.0) t = -t;
    for (i = 0; i < 4; ++i) qt[i] /= t;
}

/* Quaternion, w >= 0, of R_e = R_d R^T: from the current orientation R to the desired one. */
static void error_quat(const double R[9], const double quat_d[4], double qe[4])
{
    double Rd[9], Re[9];
    drc_quat_to_rot(quat_d, Rd);
    drc_mat3_mul_t(Rd, R, Re);
    rot_to_quat(Re, qe);
}

/* eps_e = f(theta) u from the quaternion (w, v) = (cos(theta/2), sin(theta/2) u) of R_e = R_d R^T
 * (eq. 6 and the list after it): every form is written in w and v so that theta -> 0 is regular. */
double drc_orientation_error(const double R[9], const double quat_d[4], int form, double eps_e[3])
{
    double qe[4], s, theta, k;
    int i;
    error_quat(R, quat_d, qe);
    s = sqrt(qe[1] * qe[1] + qe[2] * qe[2] + qe[3] * qe[3]);
    theta = 2.0 * atan2(s, qe[0]);
    switch (form) {
    case DRC_ORI_THETA: k = s > 0.0 ? theta / s : 0.0; break;  /* theta u */
    case DRC_ORI_TAN_HALF: k = 1.0 / qe[0]; break;               /* tan(theta/2) u = v / w */
    case DRC_ORI_SIN: k = 2.0 * qe[0]; break;                    /* sin(theta) u = 2 w v */
    default: k = 1.0; break;                                     /* sin(theta/2) u = v */
    }
    for (i = 0; i < 3; ++i) eps_e[i] = k * qe[i + 1];
    return theta;
}

/* Eq. (28): rho(sigma_min) = rho_max exp(-rho_width (sigma_min - sigma_0)^2). */
double drc_damping(double sigma_min, double rho_max, double sigma_0, double rho_width)
{
    const double d = sigma_min - sigma_0;
    return rho_max * exp(-rho_width * (d * d));
}

/* Eq. (38): V = min(1, v_max / ((kp/kd) |r_d - r|)), evaluated as kp |e| <= v_max kd -> 1, else
 * v_max kd / (kp |e|), which needs no division by kd or by a vanishing error. */
double drc_speed_scale(double kp, double kd, double v_max, double err_norm)
{
    if (!(v_max > 0.0) || kp * err_norm <= v_max * kd) return 1.0;
    return v_max * kd / (kp * err_norm);
}

/* Eq. (6) bracket on the task rows: a* = [a_d; alpha_d] + K_D([v_d; omega_d] - J q') + K_P [V eps_r; Vo eps_e]
 * - J'q', V and Vo from the speed constraint (eqs. 37-38) on the position and on the orientation rows. */
int drc_task_accel(const drc_robot *rb, const drc_trig *t, const drc_ctrl_params *p, const drc_ctrl_in *in,
                   double *a, double *J, double *eps, double *J6, double r[3], double *pos_err, double *ori_err)
{
    const drc_task *task = &rb->task[p->task];
    const int n = rb->n, m = task->m;
    double xd[6], jdqd[6], R[9], eps_r[3] = {0.0, 0.0, 0.0}, eps_e[3] = {0.0, 0.0, 0.0};
    double e2 = 0.0, eo2 = 0.0, V, Vo;
    int has_ori = 0, k, j, jp = 0, jo = 0;

    drc_task_kinematics(rb, t, in->qd, R, r, J6, jdqd);
    drc_matvec(6, n, J6, in->qd, xd);
    for (k = 0; k < m; ++k) {
        const int row = task->rows[k];
        if (row < 3) {
            eps_r[row] = in->r_d[jp++] - r[row];
            e2 += eps_r[row] * eps_r[row];
        } else {
            has_ori = 1;
        }
    }
    *pos_err = sqrt(e2);
    *ori_err = has_ori ? drc_orientation_error(R, in->quat_d, p->ori_error, eps_e) : 0.0;
    for (k = 0; k < m; ++k)
        if (task->rows[k] >= 3) eo2 += eps_e[task->rows[k] - 3] * eps_e[task->rows[k] - 3];
    V = drc_speed_scale(p->kp_pos, p->kd_pos, p->v_max, *pos_err);
    Vo = drc_speed_scale(p->kp_ori, p->kd_ori, p->omega_max, sqrt(eo2));

    jp = 0;
    for (k = 0; k < m; ++k) {
        const int row = task->rows[k];
        if (row < 3) {
            a[k] = in->a_d[jp] + p->kd_pos * (in->v_d[jp] - xd[row]) + p->kp_pos * V * eps_r[row];
            eps[k] = eps_r[row];
            ++jp;
        } else {
            a[k] = in->alpha_d[jo] + p->kd_ori * (in->omega_d[jo] - xd[row]) + p->kp_ori * Vo * eps_e[row - 3];
            eps[k] = eps_e[row - 3];
            ++jo;
        }
        a[k] -= jdqd[row];
        for (j = 0; j < n; ++j) J[k * n + j] = J6[row * n + j];
    }
    return m;
}

void drc_resolve(int scheme, int m, int n, const double *sigma, const double *U, const double *V,
                 const double *a, const double *qd, double rho, double Ts, const double *posture, double *qdd)
{
    const double rho2 = rho * rho;
    const double tol = (double)n * DBL_EPSILON * sigma[0]; /* n = max(m, n) */
    int i, j, k;
    for (j = 0; j < n; ++j) qdd[j] = 0.0;
    for (i = 0; i < m; ++i) {
        const double d = sigma[i] * sigma[i] + rho2;
        double ua = 0.0, g;
        for (k = 0; k < m; ++k) ua += U[k * m + i] * a[k];
        if (scheme == DRC_RAC) /* eq. (6): truncated pseudo-inverse, degenerate directions dropped */
            g = sigma[i] > tol ? ua / sigma[i] : 0.0;
        else /* eq. (12): sigma_i / (sigma_i^2 + rho^2) (u_i^T a*) */
            g = d > 0.0 ? sigma[i] / d * ua : 0.0;
        for (j = 0; j < n; ++j) qdd[j] += g * V[j * n + i];
    }
    for (i = 0; i < n; ++i) {
        double vx = 0.0;
        if (posture && (i >= m || !(sigma[i] > tol))) { /* the null space (laws.null_directions): N q''_0 */
            for (k = 0; k < n; ++k) vx += V[k * n + i] * posture[k];
        } else if (scheme == DRC_DRRAC) { /* eq. (26): -(1/dt) c_i (v_i^T q') v_i, c_i = 1 on the null space */
            const double c = (i < m && sigma[i] * sigma[i] + rho2 > 0.0) ? rho2 / (sigma[i] * sigma[i] + rho2) : 1.0;
            for (k = 0; k < n; ++k) vx += V[k * n + i] * qd[k];
            vx *= -c / Ts;
        } else {
            continue;
        }
        for (j = 0; j < n; ++j) qdd[j] += vx * V[j * n + i];
    }
}

/* The slower root of s^2 + kd s + kp (its real part kd/2 when the roots are complex). */
double drc_slow_pole(double kp, double kd)
{
    const double d = kd * kd / 4.0 - kp;
    return kd / 2.0 - (d > 0.0 ? sqrt(d) : 0.0);
}

double drc_vrrac_reference(const drc_robot *rb, const drc_ctrl_params *p, const drc_ctrl_in *in, const double *eps,
                           const double *J6, const double *sigma, const double *V, double *x_ff, double *x_fb,
                           double *kappa)
{
    const drc_task *task = &rb->task[p->task];
    const int n = rb->n, m = task->m;
    const double r_pos = drc_slow_pole(p->kp_pos, p->kd_pos), r_ori = drc_slow_pole(p->kp_ori, p->kd_ori);
    double e2 = 0.0, ep2 = 0.0, eo2 = 0.0, vm[DRC_N_JOINTS] = {0.0}, h[6], c = 0.0, Vp, Vo;
    int k, jp = 0, jo = 0;
    for (k = 0; k < m; ++k) {
        const double e = eps[k] * eps[k];
        e2 += e;
        if (task->rows[k] < 3) ep2 += e;
        else eo2 += e;
    }
    /* eq. (38) with kp/kd replaced by r: the reference speed is at most v_max (omega_max) */
    Vp = drc_speed_scale(r_pos, 1.0, p->v_max, sqrt(ep2));
    Vo = drc_speed_scale(r_ori, 1.0, p->omega_max, sqrt(eo2));
    for (k = 0; k < m; ++k) {
        if (task->rows[k] < 3) {
            x_ff[k] = in->v_d[jp++];
            x_fb[k] = r_pos * Vp * eps[k];
        } else {
            x_ff[k] = in->omega_d[jo++];
            x_fb[k] = r_ori * Vo * eps[k];
        }
        kappa[k] = 0.0;
    }
    /* the step damping along v_m: 2 Ts max(0, -x_ref^T h_m), h_m = J'(q, v_m) v_m on the task rows */
    for (k = 0; k < n; ++k) vm[k] = V[k * n + m - 1];
    drc_jdot_v_from_jacobian(n, J6, vm, h);
    for (k = 0; k < m; ++k) c -= (x_ff[k] + x_fb[k]) * h[task->rows[k]];
    if (c > 0.0) kappa[m - 1] = 2.0 * p->Ts * c;
    /* LM damping of the feedback, with the floor eps_mach sigma_1^2: no division of rounding by rounding */
    return p->k_mu * e2 + DBL_EPSILON * sigma[0] * sigma[0];
}

/* s / (s^2 + d2), 0 for 0/0 (the degenerate part dropped, as in RAC) */
static double damped_gain(double s, double d2)
{
    const double d = s * s + d2;
    return d > 0.0 ? s / d : 0.0;
}

void drc_resolve_vrrac(int m, int n, const double *sigma, const double *U, const double *V, const double *a,
                       const double *qd, const double *x_ff, const double *x_fb, double beta, double rho,
                       double mu2, const double *kappa, double Ts, const double *posture, double *qdd)
{
    const double b2 = beta * beta, rho2 = rho * rho;
    const double tol = (double)n * DBL_EPSILON * sigma[0]; /* n = max(m, n) */
    int i, j, k;
    for (j = 0; j < n; ++j) qdd[j] = 0.0;
    for (i = 0; i < n; ++i) {
        double w = 0.0, x;
        if (posture && (i >= m || !(sigma[i] > tol))) { /* the null space (laws.null_directions): N q''_0 */
            for (k = 0; k < n; ++k) w += V[k * n + i] * posture[k];
            for (j = 0; j < n; ++j) qdd[j] += w * V[j * n + i];
            continue;
        }
        for (k = 0; k < n; ++k) w += V[k * n + i] * qd[k];
        if (i < m) {
            const double s = sigma[i];
            double ua = 0.0, uff = 0.0, ufb = 0.0;
            for (k = 0; k < m; ++k) {
                ua += U[k * m + i] * a[k];
                uff += U[k * m + i] * x_ff[k];
                ufb += U[k * m + i] * x_fb[k];
            }
            w -= damped_gain(s, rho2 + kappa[i]) * uff + damped_gain(s, mu2 + kappa[i]) * ufb; /* - v_i^T q'_ref */
            x = (s * ua - b2 / Ts * w) / (s * s + b2);
        } else {
            x = -w / Ts; /* null space: q'_ref = 0 there */
        }
        for (j = 0; j < n; ++j) qdd[j] += x * V[j * n + i];
    }
}

/* w = q' + Ts q''*, the velocity the law commands for the end of the sample; exactly 0 where it is 0 to within
 * rounding (below 1e-9 (max |q'| + Ts max |q''*|)), as where DRRAC removes a velocity within one sample, so
 * that rounding does not pick a Coulomb torque. The rule of drrac_ctrl.controller.commanded_velocity. */
static void commanded_velocity(int n, const double *qd, const double *qdd, double Ts, double *w)
{
    double qd_max = 0.0, qdd_max = 0.0, tol;
    int i;
    for (i = 0; i < n; ++i) {
        qd_max = fmax(qd_max, fabs(qd[i]));
        qdd_max = fmax(qdd_max, fabs(qdd[i]));
    }
    tol = 1e-9 * (qd_max + Ts * qdd_max);
    for (i = 0; i < n; ++i) {
        w[i] = qd[i] + Ts * qdd[i];
        if (fabs(w[i]) <= tol) w[i] = 0.0;
    }
}

void drc_ctrl_sample(const drc_robot *rb, const drc_ctrl_params *p, const drc_ctrl_in *in, drc_joint_state *js,
                     drc_ctrl_out *out)
{
    const int n = rb->n;
    double a[DRC_N_ROWS], J[DRC_N_ROWS * DRC_N_JOINTS], U[DRC_N_ROWS * DRC_N_ROWS];
    double V[DRC_N_JOINTS * DRC_N_JOINTS], posture[DRC_N_JOINTS], eps[DRC_N_ROWS], J6[6 * DRC_N_JOINTS];
    drc_trig t;
    int m, i;

    for (i = 0; i < DRC_N_JOINTS; ++i) out->tau[i] = out->qdd_cmd[i] = out->deg_velocity[i] = out->qdd_est[i] = 0.0;
    for (i = 0; i < DRC_N_ROWS; ++i) out->sigma[i] = out->a_star[i] = 0.0;
    drc_trig_init(rb, in->q, &t); /* the one evaluation of the configuration's trigonometry */
    m = drc_task_accel(rb, &t, p, in, a, J, eps, J6, out->r, &out->pos_err, &out->ori_err);
    for (i = 0; i < m; ++i) out->a_star[i] = a[i];
    drc_svd(m, n, J, out->sigma, U, V);
    out->sigma_min = out->sigma[m - 1];
    out->rho = p->scheme == DRC_RAC ? 0.0 : drc_damping(out->sigma_min, p->rho_max, p->sigma_0, p->rho_width);
    if (p->posture) /* q''_0 = kp (q_c - q) - kd q', q_c the middle of the joint's range */
        for (i = 0; i < n; ++i)
            posture[i] = p->kp_posture * (0.5 * (rb->link[i].qlim[0] + rb->link[i].qlim[1]) - in->q[i])
                         - p->kd_posture * in->qd[i];
    if (p->scheme == DRC_VRRAC) {
        double x_ff[DRC_N_ROWS], x_fb[DRC_N_ROWS], kappa[DRC_N_ROWS];
        const double mu2 = drc_vrrac_reference(rb, p, in, eps, J6, out->sigma, V, x_ff, x_fb, kappa);
        drc_resolve_vrrac(m, n, out->sigma, U, V, a, in->qd, x_ff, x_fb, p->beta, out->rho, mu2, kappa, p->Ts,
                          p->posture ? posture : NULL, out->qdd_cmd);
    } else {
        drc_resolve(p->scheme, m, n, out->sigma, U, V, a, in->qd, out->rho, p->Ts, p->posture ? posture : NULL,
                    out->qdd_cmd);
    }
    drc_matvec_t(n, n, V, in->qd, out->deg_velocity);
    if (p->joint_control == DRC_JOINT_ROBUST_INDEPENDENT)
        drc_robust_joint(rb, p->joint_inertia, p->Ts, js, in->qd, out->qdd_cmd, out->tau, out->qdd_est);
    else if (p->model.friction && p->friction_sign == DRC_FRICTION_COMMANDED) {
        /* eq. (4) with Coulomb friction by the sign of q' + Ts q''*: a joint the law reverses within the
         * sample is compensated in its new direction */
        drc_model_opts rigid = p->model;
        double w[DRC_N_JOINTS];
        rigid.friction = 0;
        drc_rnea_trig(rb, &t, in->qd, out->qdd_cmd, &rigid, out->tau);
        commanded_velocity(n, in->qd, out->qdd_cmd, p->Ts, w);
        for (i = 0; i < n; ++i) out->tau[i] += drc_friction(&rb->link[i], in->qd[i], w[i]);
    } else /* eq. (4): tau = M(q) q''* + f(q, q'), in one Newton-Euler pass */
        drc_rnea_trig(rb, &t, in->qd, out->qdd_cmd, &p->model, out->tau);
}

/* ---- validation ---- */
/* Messages name the FMU variables, whose indices start at 1. */

/* tan(theta/2) = |v|/w: below this w the Rodrigues vector exceeds 1e12, i.e. theta is pi to within the
 * accuracy of any rotation matrix, where the Rodrigues parameters do not exist. */
#define TAN_HALF_MIN_W 1e-12

static int bad_gain(double g) { return !(g >= 0.0) || !isfinite(g); }
static int bad_flag(int f) { return f != 0 && f != 1; }

static const char J_MSG[DRC_JOINTS_NAMED][48] = {
    "joint_inertia[1] must be finite and > 0", "joint_inertia[2] must be finite and > 0",
    "joint_inertia[3] must be finite and > 0", "joint_inertia[4] must be finite and > 0",
    "joint_inertia[5] must be finite and > 0", "joint_inertia[6] must be finite and > 0",
    "joint_inertia[7] must be finite and > 0"};

const char *drc_ctrl_check_params(const drc_robot *rb, const drc_ctrl_params *p)
{
    int i;
    if (rb->n != DRC_N_JOINTS) return "robot: number of joints n must be DRC_N_JOINTS, the size the core is built for";
    if (p->scheme != DRC_RAC && p->scheme != DRC_DARAC && p->scheme != DRC_DRRAC && p->scheme != DRC_VRRAC)
        return "scheme must be 1 (RAC), 2 (DARAC), 3 (DRRAC) or 4 (VRRAC)";
    if (!(p->Ts > 0.0) || !isfinite(p->Ts)) return "Ts must be a finite sampling period > 0";
    if (p->task < 0 || p->task >= rb->n_tasks)
        return "task does not name a task of this robot (e.g. a pose task on a robot that only has 'position')";
    if (rb->task[p->task].m < 1 || rb->task[p->task].m > rb->n) return "task: the robot's task has an invalid row count";
    if (bad_gain(p->kp_pos)) return "kp_pos must be finite and >= 0";
    if (bad_gain(p->kd_pos)) return "kd_pos must be finite and >= 0";
    if (bad_gain(p->kp_ori)) return "kp_ori must be finite and >= 0";
    if (bad_gain(p->kd_ori)) return "kd_ori must be finite and >= 0";
    if (bad_gain(p->rho_max)) return "rho_max must be finite and >= 0";
    if (!isfinite(p->sigma_0)) return "sigma_0 must be finite";
    if (bad_gain(p->rho_width)) return "rho_width must be finite and >= 0";
    if (!(p->beta > 0.0) || !isfinite(p->beta)) return "beta must be finite and > 0";
    if (!(p->k_mu > 0.0) || !isfinite(p->k_mu)) return "k_mu must be finite and > 0";
    if (bad_gain(p->v_max)) return "v_max must be finite and >= 0 (0 switches the speed constraint off)";
    if (bad_gain(p->omega_max)) return "omega_max must be finite and >= 0 (0 switches the speed constraint off)";
    if (bad_flag(p->posture)) return "posture must be 0 or 1";
    if (bad_gain(p->kp_posture)) return "kp_posture must be finite and >= 0";
    if (bad_gain(p->kd_posture)) return "kd_posture must be finite and >= 0";
    if (p->ori_error < DRC_ORI_THETA || p->ori_error > DRC_ORI_SIN_HALF)
        return "ori_error must be 1 (theta), 2 (tan(theta/2)), 3 (sin(theta)) or 4 (sin(theta/2))";
    if (p->joint_control != DRC_JOINT_COMPUTED_TORQUE && p->joint_control != DRC_JOINT_ROBUST_INDEPENDENT)
        return "joint_control must be 1 (computed_torque) or 2 (robust_independent)";
    for (i = 0; i < rb->n; ++i)
        if (!(p->joint_inertia[i] > 0.0) || !isfinite(p->joint_inertia[i])) return J_MSG[i];
    if (bad_flag(p->model.gravity)) return "model.gravity must be 0 or 1";
    if (bad_flag(p->model.friction)) return "model.friction must be 0 or 1";
    if (bad_flag(p->model.armature)) return "model.armature must be 0 or 1";
    if (p->friction_sign != DRC_FRICTION_MEASURED && p->friction_sign != DRC_FRICTION_COMMANDED)
        return "friction_sign must be 1 (measured) or 2 (commanded)";
    return NULL;
}

static const char Q_MSG[DRC_JOINTS_NAMED][24] = {"q[1] is NaN or Inf", "q[2] is NaN or Inf", "q[3] is NaN or Inf",
                                                   "q[4] is NaN or Inf", "q[5] is NaN or Inf", "q[6] is NaN or Inf",
                                                   "q[7] is NaN or Inf"};
static const char QD_MSG[DRC_JOINTS_NAMED][24] = {"qd[1] is NaN or Inf", "qd[2] is NaN or Inf",
                                                    "qd[3] is NaN or Inf", "qd[4] is NaN or Inf",
                                                    "qd[5] is NaN or Inf", "qd[6] is NaN or Inf",
                                                    "qd[7] is NaN or Inf"};
static const char POS_MSG[3][3][24] = {
    {"r_d[1] is NaN or Inf", "r_d[2] is NaN or Inf", "r_d[3] is NaN or Inf"},
    {"v_d[1] is NaN or Inf", "v_d[2] is NaN or Inf", "v_d[3] is NaN or Inf"},
    {"a_d[1] is NaN or Inf", "a_d[2] is NaN or Inf", "a_d[3] is NaN or Inf"}};
static const char ORI_MSG[2][3][32] = {
    {"omega_d[1] is NaN or Inf", "omega_d[2] is NaN or Inf", "omega_d[3] is NaN or Inf"},
    {"alpha_d[1] is NaN or Inf", "alpha_d[2] is NaN or Inf", "alpha_d[3] is NaN or Inf"}};

const char *drc_ctrl_check_inputs(const drc_robot *rb, const drc_ctrl_params *p, const drc_ctrl_in *in)
{
    const drc_task *task = &rb->task[p->task];
    int i, k, jp = 0, jo = 0, has_ori = 0;
    for (i = 0; i < rb->n; ++i) {
        if (!isfinite(in->q[i])) return Q_MSG[i];
        if (!isfinite(in->qd[i])) return QD_MSG[i];
    }
    for (k = 0; k < task->m; ++k) {
        if (task->rows[k] < 3) {
            if (!isfinite(in->r_d[jp])) return POS_MSG[0][jp];
            if (!isfinite(in->v_d[jp])) return POS_MSG[1][jp];
            if (!isfinite(in->a_d[jp])) return POS_MSG[2][jp];
            ++jp;
        } else {
            has_ori = 1;
            if (!isfinite(in->omega_d[jo])) return ORI_MSG[0][jo];
            if (!isfinite(in->alpha_d[jo])) return ORI_MSG[1][jo];
            ++jo;
        }
    }
    if (has_ori) {
        for (i = 0; i < 4; ++i)
            if (!isfinite(in->quat_d[i])) return "quat_d has a NaN or Inf entry";
        if (in->quat_d[0] == 0.0 && in->quat_d[1] == 0.0 && in->quat_d[2] == 0.0 && in->quat_d[3] == 0.0)
            return "quat_d is the zero quaternion; give a unit quaternion [w, x, y, z]";
        if (p->ori_error == DRC_ORI_TAN_HALF) {
            double R[9], r[3], qe[4];
            drc_tool_pose(rb, in->q, R, r);
            error_quat(R, in->quat_d, qe);
            if (qe[0] <= TAN_HALF_MIN_W)
                return "ori_error 2 (tan(theta/2)) is undefined at an orientation error of pi (quat_d is "
                       "half a turn from the current orientation); use ori_error 1, 3 or 4";
        }
    }
    return NULL;
}
