"""The C text of the exported controllers: one section per compiled function of adrcarm.control.

Each section is the C form of one compiled function, the same operations in the same order, named
as it is (``PFX_fal`` is :func:`adrcarm.control.primitives.fal`, ``PFX_adrc_velocity`` is
:func:`adrcarm.control.adrc.adrc_velocity` ...), so that a C compiler that neither contracts
``a * b + c`` into a fused multiply-add nor reorders (``-std=c99 -O2 -ffp-contract=off``) gives
the compiled controller's numbers bit for bit (tests/export checks every section against its
compiled twin on random inputs, and the whole controller in the loop).

A kind is the list of its sections (:data:`KIND_SECTIONS`); a new stage (as the current-command
filter, ``biquad``) or a new kind is a new section and an entry there. The feedforward of the
nominal model is :mod:`.feedforward`, added with ``generate(..., feedforward=True)``. ``PFX_`` is replaced by the
library's prefix, ``NJ`` by the number of joints. Reference tables of the compiled records (read
at row ``k`` of the tick) become the fields of ``PFX_input``, which the drive fills every tick.

``PFX_real`` is ``double``, or ``float`` when the library is compiled with ``-DPFX_FLOAT``
(``<tgmath.h>`` picks ``powf``, ``sqrtf`` ...; every literal is written ``R(x)``, of that type).
"""

from __future__ import annotations

__all__ = ["PRELUDE", "SECTIONS", "KIND_SECTIONS", "TASK_DECLS"]

#: the top of the source file: headers, the literal macro
PRELUDE = r"""#include <tgmath.h>
#include "PFX.h"

#define R(x) ((PFX_real)(x))
"""

SECTIONS: dict[str, str] = {}

# --- primitives (adrcarm.control.primitives, adrcarm.control._ops) ------------------------------
SECTIONS["fal"] = r"""
/* fal(e, alpha, delta) = e max(|e|, delta)^(alpha - 1), Eq. 16 (primitives.fal). */
PFX_real PFX_fal(PFX_real e, PFX_real alpha, PFX_real delta)
{
    PFX_real a = fabs(e);
    PFX_real m = a >= delta ? a : delta;
    if (m > R(0.0)) {
        if (alpha == R(1.0))
            return e;
        return e * pow(m, alpha - R(1.0));
    }
    return R(0.0);
}
"""

SECTIONS["limit"] = r"""
/* sat(x) = min(max(x, -lim), lim), the symmetric amplitude limit (_ops.limit). */
PFX_real PFX_limit(PFX_real x, PFX_real lim)
{
    PFX_real lo = -lim;
    PFX_real a = x >= lo ? x : lo;
    return a <= lim ? a : lim;
}
"""

SECTIONS["limit_filter"] = r"""
/* Limit x to |x| <= lim, then low-pass it into y: y += c (sat(x) - y) when filtered, else
   y = sat(x); clipped = sat(x); with track, saturated |= (sat(x) != x) (_ops.limit_filter). */
void PFX_limit_filter(const PFX_real *x, const PFX_real *lim, const PFX_real *c, int filtered,
                      PFX_real *y, PFX_real *clipped, int track, int *saturated)
{
    for (int j = 0; j < NJ; j++) {
        PFX_real s = PFX_limit(x[j], lim[j]);
        if (track && s != x[j])
            saturated[j] = 1;
        if (filtered) {
            clipped[j] = s;
            y[j] = y[j] + c[j] * (s - y[j]);
        } else {
            y[j] = s;
            clipped[j] = s;
        }
    }
}
"""

SECTIONS["fhan"] = r"""
static PFX_real PFX_sign(PFX_real x)
{
    if (x > R(0.0))
        return R(1.0);
    if (x < R(0.0))
        return R(-1.0);
    return R(0.0);
}

/* fsg(x, d) = (sign(x + d) - sign(x - d)) / 2, Eq. 17 (primitives._fsg). */
static PFX_real PFX_fsg(PFX_real x, PFX_real d)
{
    return R(0.5) * (PFX_sign(x + d) - PFX_sign(x - d));
}

/* Han's time-optimal synthesis function, Eq. 17 (primitives.fhan). */
PFX_real PFX_fhan(PFX_real x1, PFX_real x2, PFX_real r, PFX_real h0)
{
    PFX_real d = r * h0 * h0;
    PFX_real a0 = h0 * x2;
    PFX_real y = x1 + a0;
    PFX_real sy = PFX_fsg(y, d);
    PFX_real a = a0 + y;
    if (sy != R(1.0)) {
        PFX_real a1 = sqrt(d * (d + R(8.0) * fabs(y)));
        PFX_real a2 = a0 + copysign(R(0.5) * (a1 - d), y);
        a = sy == R(0.0) ? a2 : a * sy + a2 * (R(1.0) - sy);
    }
    PFX_real sa = PFX_fsg(a, d);
    if (sa == R(1.0))
        return -r * a / d;
    if (sa == R(0.0))
        return -r * copysign(R(1.0), a);
    return (-r * a / d) * sa - r * copysign(R(1.0), a) * (R(1.0) - sa);
}
"""

SECTIONS["td_step"] = r"""
/* One step of the tracking differentiator, Eq. 18, every channel (primitives.td_step):
   fh = fhan(x1 - v, x2, r, h0); x1 += h0 x2; x2 += h0 fh. */
void PFX_td_step(PFX_real *x1, PFX_real *x2, const PFX_real *v, const PFX_real *r, PFX_real h0)
{
    for (int j = 0; j < NJ; j++) {
        PFX_real fh = PFX_fhan(x1[j] - v[j], x2[j], r[j], h0);
        x1[j] = x1[j] + h0 * x2[j];
        x2[j] = x2[j] + h0 * fh;
    }
}
"""

SECTIONS["biquad"] = r"""
/* One sample of every joint's biquad cascade, in place: x[j] <- H_j(x[j]); coef [NJ][S][5] =
   b0, b1, b2, a1, a2 of each section (primitives.current_filter_coefficients, written as
   constants), z [NJ][S][2] the sections' states, direct form II transposed:
   y = b0 v + z1, z1 <- b1 v - a1 y + z2, z2 <- b2 v - a2 y (primitives.biquad_step). */
void PFX_biquad_step(PFX_real *x, const PFX_real *coef, PFX_real *z)
{
    for (int j = 0; j < NJ; j++) {
        PFX_real v = x[j];
        for (int i = 0; i < PFX_FILTER_SECTIONS; i++) {
            const PFX_real *c = coef + (j * PFX_FILTER_SECTIONS + i) * 5;
            PFX_real *zi = z + (j * PFX_FILTER_SECTIONS + i) * 2;
            PFX_real y = c[0] * v + zi[0];
            zi[0] = c[1] * v - c[3] * y + zi[1];
            zi[1] = c[2] * v - c[4] * y;
            v = y;
        }
        x[j] = v;
    }
}

/* Set every joint's cascade at rest at the constant input x[j] (each section has a DC gain of
   1): z2 = (b2 - a2) x, z1 = (b1 - a1) x + z2 (primitives.biquad_hold). */
void PFX_biquad_hold(const PFX_real *x, const PFX_real *coef, PFX_real *z)
{
    for (int j = 0; j < NJ; j++) {
        for (int i = 0; i < PFX_FILTER_SECTIONS; i++) {
            const PFX_real *c = coef + (j * PFX_FILTER_SECTIONS + i) * 5;
            PFX_real *zi = z + (j * PFX_FILTER_SECTIONS + i) * 2;
            zi[1] = (c[2] - c[4]) * x[j];
            zi[0] = (c[1] - c[3]) * x[j] + zi[1];
        }
    }
}
"""

# --- observers (adrcarm.control.eso); z is rows x NJ, row-major -------------------------------
SECTIONS["eso"] = r"""
/* Observer error e = z1 - y_k (eso.eso_error). */
void PFX_eso_error(const PFX_real *z, const PFX_real *y, PFX_real *e)
{
    for (int j = 0; j < NJ; j++)
        e[j] = z[j] - y[j];
}

/* Euler step of the nonlinear ESO, Eq. 19/20 (rows = 2) and Eq. 30/32 (rows = 3)
   (eso.euler_eso_predict). */
void PFX_euler_eso_predict(PFX_real *z, int rows, const PFX_real *e, const PFX_real *u, PFX_real h,
                           const PFX_real *beta, const PFX_real *alpha, const PFX_real *delta,
                           const PFX_real *live, int use_live)
{
    for (int j = 0; j < NJ; j++) {
        PFX_real ej = e[j];
        PFX_real g0 = -h * beta[j] * PFX_fal(ej, alpha[j], delta[j]);
        PFX_real g1 = -h * beta[NJ + j] * PFX_fal(ej, alpha[NJ + j], delta[NJ + j]);
        if (rows == 2) {
            if (use_live)
                g1 = g1 * live[j];
            z[j] = z[j] + (g0 + (z[NJ + j] + u[j]) * h);
            z[NJ + j] = z[NJ + j] + g1;
        } else {
            PFX_real g2 = -h * beta[2 * NJ + j] * PFX_fal(ej, alpha[2 * NJ + j], delta[2 * NJ + j]);
            if (use_live)
                g2 = g2 * live[j];
            PFX_real z1 = z[j], z2 = z[NJ + j], z3 = z[2 * NJ + j];
            z[j] = z1 + (g0 + z2 * h);
            z[NJ + j] = z2 + (g1 + (z3 + u[j]) * h);
            z[2 * NJ + j] = z3 + g2;
        }
    }
}

/* Current-estimator correction of the exact linear ESO, z -= L (z1 - y_k)
   (eso.discrete_eso_correct). */
void PFX_discrete_eso_correct(PFX_real *z, int rows, const PFX_real *y, const PFX_real *L, PFX_real *e,
                              const PFX_real *live, int use_live)
{
    for (int j = 0; j < NJ; j++) {
        PFX_real ej = z[j] - y[j];
        e[j] = ej;
        for (int i = 0; i < rows; i++) {
            PFX_real le = L[i * NJ + j] * ej;
            if (use_live && i == rows - 1)
                le = le * live[j];
            z[i * NJ + j] = z[i * NJ + j] - le;
        }
    }
}

/* Exact ZOH prediction of the linear ESO, z <- Phi z + Gamma u (eso.discrete_eso_predict). */
void PFX_discrete_eso_predict(PFX_real *z, int rows, const PFX_real *u, PFX_real h)
{
    for (int j = 0; j < NJ; j++) {
        if (rows == 2) {
            z[j] = z[j] + (z[NJ + j] + u[j]) * h;
        } else {
            PFX_real t = z[2 * NJ + j] + u[j];
            z[j] = z[j] + t * (h * h / R(2.0));
            z[j] = z[j] + z[NJ + j] * h;
            z[NJ + j] = z[NJ + j] + t * h;
        }
    }
}

/* The measurement and the input halves of an ESO step, by observer kind (adrc.eso_correct,
   adrc.eso_predict). */
static void PFX_eso_correct(int kind, PFX_real *z, int rows, const PFX_real *y, PFX_real *e,
                            const PFX_real *L, const PFX_real *live, int use_live)
{
    if (kind == PFX_ESO_EXACT)
        PFX_discrete_eso_correct(z, rows, y, L, e, live, use_live);
    else
        PFX_eso_error(z, y, e);
}

static void PFX_eso_predict(int kind, PFX_real *z, int rows, const PFX_real *e, const PFX_real *u,
                            PFX_real h, const PFX_real *beta, const PFX_real *alpha,
                            const PFX_real *delta, const PFX_real *live, int use_live)
{
    if (kind == PFX_ESO_EXACT)
        PFX_discrete_eso_predict(z, rows, u, h);
    else
        PFX_euler_eso_predict(z, rows, e, u, h, beta, alpha, delta, live, use_live);
}
"""

# --- the feedback of a tick (adrcarm.control.base) --------------------------------------------
SECTIONS["feedback"] = r"""
/* Start the feedback at the encoder value y0: TD at (y0, 0), the command TD at the first
   reference sample, the reference of tick 0 (base.reset_feedback). */
static void PFX_reset_feedback(const PFX_params *p, PFX_state *s, const PFX_real *y0, const PFX_input *in)
{
    (void)p;
    for (int j = 0; j < NJ; j++) {
        s->td[0][j] = y0[j];
        s->td[1][j] = R(0.0);
        s->tdr[0][j] = in->q_m[j];
        s->tdr[1][j] = in->qd_m[j];
        s->y_prev[j] = y0[j];
        s->y_pos[j] = y0[j];
        s->y_vel[j] = R(0.0);
        s->q_m[j] = in->q_m[j];
        s->qd_m[j] = in->qd_m[j];
    }
    s->k_done[0] = -1;
}

/* Feedback of tick k, once per tick whichever task runs first: the TD step on the encoder
   (Eq. 18/36), the velocity feedback, the command TD (base.sample_feedback). */
static void PFX_sample_feedback(const PFX_params *p, PFX_state *s, long long k, const PFX_real *y,
                                const PFX_input *in)
{
    if (k == s->k_done[0])
        return;
    s->k_done[0] = k;
    if (p->use_td)
        PFX_td_step(s->td[0], s->td[1], y, p->td_r, p->h0);
    if (p->fb_vel == PFX_FB_VEL_TD) {
        for (int j = 0; j < NJ; j++)
            s->y_vel[j] = s->td[1][j];
    } else if (p->fb_vel == PFX_FB_VEL_DIFFERENCE) {
        for (int j = 0; j < NJ; j++) {
            s->y_vel[j] = (y[j] - s->y_prev[j]) * p->inv_h_fast;
            s->y_prev[j] = y[j];
        }
    }
    if (p->td_ref_on) {
        PFX_td_step(s->tdr[0], s->tdr[1], in->q_m, p->td_ref_r, p->h0);
        for (int j = 0; j < NJ; j++) {
            s->q_m[j] = s->tdr[1][j] * p->h0 + s->tdr[0][j];
            s->qd_m[j] = s->tdr[1][j];
        }
    }
}

/* Sample tick k (if not yet) and set the position feedback y_pos and the reference q_m, qd_m of
   t_k (base.position_inputs). */
static void PFX_position_inputs(const PFX_params *p, PFX_state *s, long long k, const PFX_real *y,
                                const PFX_input *in)
{
    PFX_sample_feedback(p, s, k, y, in);
    for (int j = 0; j < NJ; j++) {
        if (p->fb_pos_td)
            s->y_pos[j] = s->td[1][j] * p->h0 + s->td[0][j];
        else
            s->y_pos[j] = y[j];
        if (!p->td_ref_on) {
            s->q_m[j] = in->q_m[j];
            s->qd_m[j] = in->qd_m[j];
        }
    }
}
"""

# --- the cascade ADRC (adrcarm.control.adrc), Eq. 19-20 -----------------------------------------
SECTIONS["adrc"] = r"""
/* Start at rest at y0: ESO1 at (y0, 0), ESO2 at (0, 0), u1 = 0, u = sat(u_ff) (adrc.adrc_reset). */
void PFX_reset(const PFX_params *p, PFX_state *s, const PFX_real *y0, const PFX_input *in)
{
    PFX_reset_feedback(p, s, y0, in);
    for (int j = 0; j < NJ; j++) {
        s->z1[0][j] = y0[j];
        s->z1[1][j] = R(0.0);
        s->z2[0][j] = R(0.0);
        s->z2[1][j] = R(0.0);
        s->e_o1[j] = R(0.0);
        s->e_o2[j] = R(0.0);
        s->live1[j] = R(1.0);
        s->live2[j] = R(1.0);
        s->z11[j] = y0[j];
        s->z12[j] = R(0.0);
        s->z21[j] = R(0.0);
        s->z22[j] = R(0.0);
        s->u1[j] = R(0.0);
        s->u1_fb[j] = R(0.0);
        s->u1_eso[j] = R(0.0);
        s->u_i[j] = R(0.0);
        s->e1[j] = R(0.0);
        s->e2[j] = R(0.0);
        s->u_ff[j] = in->u_ff[j];
        s->u[j] = PFX_limit(s->u_ff[j], p->i_max[j]);
        s->sat2[j] = 0;
    }
    if (p->iq_filt)                   /* the current filter at rest at the first command */
        PFX_biquad_hold(s->u_ff, &p->iq_coef[0][0][0], &s->iq_z[0][0][0]);
}

/* Position task, every h1, Eq. 19 (adrc.adrc_position). */
void PFX_position(const PFX_params *p, PFX_state *s, long long k, const PFX_real *y, const PFX_input *in)
{
    PFX_position_inputs(p, s, k, y, in);
    if (p->freeze) {
        for (int j = 0; j < NJ; j++) {
            s->live1[j] = s->sat2[j] ? R(0.0) : R(1.0);
            s->sat2[j] = 0;
        }
    }
    PFX_eso_correct(p->eso1, &s->z1[0][0], 2, s->y_pos, s->e_o1, &p->L1[0][0], s->live1, p->freeze);
    if (!p->aligned)
        PFX_eso_predict(p->eso1, &s->z1[0][0], 2, s->e_o1, s->u1_eso, p->h1, &p->beta_e1[0][0],
                        &p->alpha_e1[0][0], &p->delta_e1[0][0], s->live1, p->freeze);
    for (int j = 0; j < NJ; j++) {
        s->z11[j] = s->z1[0][j];
        s->z12[j] = s->z1[1][j];
        s->e1[j] = s->q_m[j] - s->z11[j];
        s->tmp[j] = p->beta1[j] * PFX_fal(s->e1[j], p->law_alpha[j], p->law_delta[j]) - s->z12[j];
        if (p->vff == PFX_VFF_POSITION)
            s->tmp[j] = s->tmp[j] + s->qd_m[j];
    }
    PFX_limit_filter(s->tmp, p->v_max, p->c1, p->filt1, s->u1_fb, s->u1_clip, 0, s->sat2);
    for (int j = 0; j < NJ; j++) {
        if (p->vff == PFX_VFF_VELOCITY) {
            PFX_real v;
            if (!p->td_ref_on)
                v = (in->q_m_next[j] - in->q_m[j]) * p->inv_h1 + s->u1_fb[j];
            else
                v = s->qd_m[j] + s->u1_fb[j];
            s->u1_eso[j] = PFX_limit(v, p->v_max[j]);
        } else {
            s->u1[j] = s->u1_fb[j];
            s->u1_eso[j] = s->u1_fb[j];
        }
    }
    if (p->aligned)
        PFX_eso_predict(p->eso1, &s->z1[0][0], 2, s->e_o1, s->u1_eso, p->h1, &p->beta_e1[0][0],
                        &p->alpha_e1[0][0], &p->delta_e1[0][0], s->live1, p->freeze);
}

/* Velocity task, every h2, Eq. 20 (adrc.adrc_velocity); writes the current command into u. */
void PFX_velocity(const PFX_params *p, PFX_state *s, long long k, const PFX_real *y, const PFX_input *in,
                  PFX_real *u)
{
    PFX_sample_feedback(p, s, k, y, in);
    for (int j = 0; j < NJ; j++) {
        s->u_ff[j] = in->u_ff[j];
        if (p->vff == PFX_VFF_VELOCITY) {
            PFX_real qd = !p->td_ref_on ? in->qd_m[j] : s->qd_m[j];
            s->u1[j] = PFX_limit(s->u1_fb[j] + qd, p->v_max[j]);
        }
    }
    PFX_eso_correct(p->eso2, &s->z2[0][0], 2, s->y_vel, s->e_o2, &p->L2[0][0], s->live2, 0);
    if (!p->aligned)
        PFX_eso_predict(p->eso2, &s->z2[0][0], 2, s->e_o2, s->u_i, p->h2, &p->beta_e2[0][0],
                        &p->alpha_e2[0][0], &p->delta_e2[0][0], s->live2, 0);
    for (int j = 0; j < NJ; j++) {
        s->z21[j] = s->z2[0][j];
        s->z22[j] = s->z2[1][j];
        s->e2[j] = s->u1[j] - s->z21[j];
        PFX_real u_a = p->beta2[j] * PFX_fal(s->e2[j], p->law_alpha[j], p->law_delta[j]);
        s->tmp[j] = (u_a - s->z22[j]) * p->inv_b0[j] + s->u_ff[j];
    }
    if (p->iq_filt)                   /* low-pass and notches on the command, before its limit */
        PFX_biquad_step(s->tmp, &p->iq_coef[0][0][0], &s->iq_z[0][0][0]);
    PFX_limit_filter(s->tmp, p->i_max, p->c2, p->filt2, s->u, s->u_clip, p->freeze, s->sat2);
    for (int j = 0; j < NJ; j++) {
        s->u_i[j] = (s->u[j] - s->u_ff[j]) * p->b0[j];
        if (p->add_acc) {
            s->tmp[j] = s->u_i[j] + in->qdd_m[j];
            if (!p->aligned)
                s->u_i[j] = s->tmp[j];
        }
    }
    if (p->aligned)
        PFX_eso_predict(p->eso2, &s->z2[0][0], 2, s->e_o2, p->add_acc ? s->tmp : s->u_i, p->h2,
                        &p->beta_e2[0][0], &p->alpha_e2[0][0], &p->delta_e2[0][0], s->live2, 0);
    for (int j = 0; j < NJ; j++)
        u[j] = s->u[j];
}
"""

# --- the PI cascade (adrcarm.control.pi), Eq. 36-38 ---------------------------------------------
SECTIONS["pi"] = r"""
/* e_int += h e unless clamp and the output is saturated with e driving it further
   (pi.integrate_clamped). */
void PFX_integrate_clamped(PFX_real *e_int, const PFX_real *e, PFX_real h, const PFX_real *raw,
                           const PFX_real *sat, int clamp)
{
    for (int j = 0; j < NJ; j++)
        if (!clamp || (raw[j] - sat[j]) * e[j] <= R(0.0))
            e_int[j] = e_int[j] + e[j] * h;
}

/* Start at rest at y0: integrators zero, u1 = 0, current sat(u_ff) (0 without feedforward)
   (pi.pi_reset). */
void PFX_reset(const PFX_params *p, PFX_state *s, const PFX_real *y0, const PFX_input *in)
{
    PFX_reset_feedback(p, s, y0, in);
    for (int j = 0; j < NJ; j++) {
        s->x1[j] = y0[j];
        s->x2[j] = R(0.0);
        s->e0[j] = R(0.0);
        s->e1[j] = R(0.0);
        s->e2[j] = R(0.0);
        s->e3[j] = R(0.0);
        s->u1[j] = R(0.0);
        s->u1_fb[j] = R(0.0);
        s->u_acc[j] = R(0.0);
        s->v_excess[j] = R(0.0);
        s->u_ff[j] = p->ff_on ? in->u_ff[j] : R(0.0);
        s->u[j] = PFX_limit(s->u_ff[j], p->i_max[j]);
    }
    if (p->iq_filt)                   /* the current filter at rest at the first command */
        PFX_biquad_hold(s->u_ff, &p->iq_coef[0][0][0], &s->iq_z[0][0][0]);
}

/* Position task, every h1, Eq. 37 (pi.pi_position). */
void PFX_position(const PFX_params *p, PFX_state *s, long long k, const PFX_real *y, const PFX_input *in)
{
    PFX_position_inputs(p, s, k, y, in);
    for (int j = 0; j < NJ; j++) {
        s->x1[j] = s->y_pos[j];
        s->e1[j] = s->q_m[j] - s->x1[j];
        PFX_real r = p->beta1[j] * PFX_fal(s->e1[j], p->prop_alpha[j], p->fal_delta[j]);
        if (p->has_i1)
            r = r + p->beta0[j] * PFX_fal(s->e0[j], p->int_alpha[j], p->fal_delta[j]);
        if (p->vff == PFX_VFF_POSITION)
            r = r + s->qd_m[j];
        s->raw[j] = r;
    }
    PFX_limit_filter(s->raw, p->v_max, p->c1, p->filt1, s->u1_fb, s->u1_clip, 0, s->sat);
    for (int j = 0; j < NJ; j++) {
        if (p->vff != PFX_VFF_VELOCITY)
            s->u1[j] = s->u1_fb[j];
        else if (p->has_i1)
            s->raw[j] = s->raw[j] + s->v_excess[j];
    }
    if (p->has_i1)
        PFX_integrate_clamped(s->e0, s->e1, p->h1, s->raw, s->u1_clip, p->clamp);
}

/* Velocity task, every h2, Eq. 38 (pi.pi_velocity); writes the current command into u. */
void PFX_velocity(const PFX_params *p, PFX_state *s, long long k, const PFX_real *y, const PFX_input *in,
                  PFX_real *u)
{
    PFX_sample_feedback(p, s, k, y, in);
    for (int j = 0; j < NJ; j++) {
        s->x2[j] = s->y_vel[j];
        if (p->vff == PFX_VFF_VELOCITY) {
            PFX_real qd = !p->td_ref_on ? in->qd_m[j] : s->qd_m[j];
            PFX_real u1 = s->u1_fb[j] + qd;
            s->u1[j] = PFX_limit(u1, p->v_max[j]);
            s->v_excess[j] = u1 - s->u1[j];
        }
        s->e3[j] = s->u1[j] - s->x2[j];
        PFX_real acc = p->beta3[j] * PFX_fal(s->e3[j], p->prop_alpha[j], p->fal_delta[j]);
        if (p->has_i2)
            acc = acc + p->beta2[j] * PFX_fal(s->e2[j], p->int_alpha[j], p->fal_delta[j]);
        s->u_acc[j] = acc;
        PFX_real r = acc * p->inv_b0[j];
        if (p->ff_on) {
            s->u_ff[j] = in->u_ff[j];
            r = r + s->u_ff[j];
        }
        s->raw[j] = r;
    }
    if (p->iq_filt)                   /* low-pass and notches on the command, before its limit */
        PFX_biquad_step(s->raw, &p->iq_coef[0][0][0], &s->iq_z[0][0][0]);
    PFX_limit_filter(s->raw, p->i_max, p->c2, p->filt2, s->u, s->u_clip, 0, s->sat);
    if (p->has_i2)
        PFX_integrate_clamped(s->e2, s->e3, p->h2, s->raw, s->u_clip, p->clamp);
    for (int j = 0; j < NJ; j++)
        u[j] = s->u[j];
}
"""

_COMMON = ("fal", "limit", "limit_filter", "fhan", "td_step", "biquad", "feedback")
#: the sections of each exportable kind's source, in order (a kind's controller section last)
KIND_SECTIONS: dict[str, tuple[str, ...]] = {
    "adrc": _COMMON + ("eso", "adrc"),
    "adrc-leso": _COMMON + ("eso", "adrc"),
    "pi": _COMMON + ("pi",),
    "pi+ff": _COMMON + ("pi",),
    # the PI's compiled tasks with linear laws (IndustrialConfig.as_pi): the same C
    "industrial": _COMMON + ("pi",),
}

#: the declarations every library's header holds after its structs (the tasks, the primitives)
TASK_DECLS = r"""
void PFX_reset(const PFX_params *p, PFX_state *s, const PFX_real *y0, const PFX_input *in);
void PFX_position(const PFX_params *p, PFX_state *s, long long k, const PFX_real *y, const PFX_input *in);
void PFX_velocity(const PFX_params *p, PFX_state *s, long long k, const PFX_real *y, const PFX_input *in,
                  PFX_real *u);
PFX_real PFX_fal(PFX_real e, PFX_real alpha, PFX_real delta);
PFX_real PFX_limit(PFX_real x, PFX_real lim);
PFX_real PFX_fhan(PFX_real x1, PFX_real x2, PFX_real r, PFX_real h0);
void PFX_td_step(PFX_real *x1, PFX_real *x2, const PFX_real *v, const PFX_real *r, PFX_real h0);
void PFX_limit_filter(const PFX_real *x, const PFX_real *lim, const PFX_real *c, int filtered,
                      PFX_real *y, PFX_real *clipped, int track, int *saturated);
void PFX_biquad_step(PFX_real *x, const PFX_real *coef, PFX_real *z);
void PFX_biquad_hold(const PFX_real *x, const PFX_real *coef, PFX_real *z);
"""

#: declarations of the sections some kinds have
SECTION_DECLS = {
    "eso": r"""
void PFX_eso_error(const PFX_real *z, const PFX_real *y, PFX_real *e);
void PFX_euler_eso_predict(PFX_real *z, int rows, const PFX_real *e, const PFX_real *u, PFX_real h,
                           const PFX_real *beta, const PFX_real *alpha, const PFX_real *delta,
                           const PFX_real *live, int use_live);
void PFX_discrete_eso_correct(PFX_real *z, int rows, const PFX_real *y, const PFX_real *L, PFX_real *e,
                              const PFX_real *live, int use_live);
void PFX_discrete_eso_predict(PFX_real *z, int rows, const PFX_real *u, PFX_real h);
""",
    "pi": r"""
void PFX_integrate_clamped(PFX_real *e_int, const PFX_real *e, PFX_real h, const PFX_real *raw,
                           const PFX_real *sat, int clamp);
""",
}
