/*
 * auv_mj.physics._hydro: the hydrodynamic forces of the 3-DOF flat-fish model that MuJoCo does not supply
 * itself, as a native `mjcb_passive` callback.
 *
 * Target model (Fossen 2021, eq. 6.111 with a relative-velocity current; Lakhekar et al. 2024 eqs. 4-7
 * typo-corrected, docs/model.md §1.1), body frame (x fwd, y port, z up):
 *
 *     M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r = tau
 *
 * with nu = (u, v, r), nu_r = nu - (u_c, v_c, 0) the velocity relative to an irrotational current
 * that is constant in the world frame, M_A = diag(a_x, a_y, a_r) = -diag(X_udot, Y_vdot, N_rdot),
 * D(nu_r) nu_r = (X_u u_r + X_uu u_r|u_r|, Y_v v_r + Y_vv v_r|v_r|, N_r r + N_rr r|r|).
 *
 * Where each term comes from:
 *   M_RB, C_RB         MuJoCo rigid body (slide x, slide y, hinge z; CoM on the hinge axis).
 *   a_r (yaw M_A)      MuJoCo: hinge armature = -N_rdot (exact, the hinge axis is body z).
 *   C_A(nu_r) nu_r     MuJoCo ellipsoid fluid model, velocity terms only, with the geom's virtual
 *                      masses overwritten by the identified derivatives, fluidcoef = 0, and the
 *                      current as opt.wind. Read here from d->qfrc_fluid (computed before this
 *                      callback in mj_passive), never recomputed.
 *   -a_x, -a_y nu_r_dot  THIS CALLBACK, by algebraic elimination: nu_dot is solved from the full
 *                      model using every force MuJoCo will apply, and the force that makes MuJoCo's
 *                      rigid-body integration produce exactly that nu_dot is added to qfrc_passive.
 *                      MuJoCo's fluid model omits this term (it passes NULL for the acceleration).
 *   D(nu_r) nu_r       THIS CALLBACK (Fossen-style per-axis linear + quadratic damping).
 *   tau_E              THIS CALLBACK: body-frame disturbance forces from d->userdata[0..2].
 *
 * Because the callback is re-evaluated at every RK4 stage, the scheme is exact to the integrator's
 * order (not first order, as a force held in qfrc_applied would be).
 *
 * Parameters live in the model, as the FIRST custom numeric field (name "auv_mj_hydro"), so that each
 * simulation of a mujoco.batch.Batch can carry its own values and the callback is thread-safe:
 *
 *   data[0]  magic number AUV_MJ_MAGIC (guards against other models: the callback is process-global)
 *   data[1]  enable (0: do nothing, for "bare" stepping of the same model)
 *   data[2]  a_x = -X_udot [kg]        data[3]  a_y = -Y_vdot [kg]
 *   data[4]  X_u  [kg/s]               data[5]  X_uu [kg/m]
 *   data[6]  Y_v  [kg/s]               data[7]  Y_vv [kg/m]
 *   data[8]  N_r  [kg m^2/s]           data[9]  N_rr [kg m^2]
 *   data[10] hull body id
 *
 * The hull's three joints must be the model's dofs 0, 1, 2 (slide x, slide y, hinge z) and qpos 0-2;
 * auv_mj/physics/model.py builds the model that way and checks it.
 */
#include <math.h>
#include <stdint.h>

#include <Python.h>
#include <mujoco/mujoco.h>

#define AUV_MJ_MAGIC 7391.0
#define AUV_MJ_NPARAM 11

/* Generalized force (world frame, dofs 0-2) that the actuators will apply at this stage.
 * qfrc_actuator is computed after mj_passive, so it is recomputed here for the actuator types the
 * model builder uses: gaintype fixed, biastype none, dyntype none / filter / filterexact, ctrl
 * clamped to ctrlrange, force clamped to forcerange, moments from the transmission computed in
 * mj_fwdPosition. Returns 0 if an actuator of another type is present. */
static int actuator_force(const mjModel* m, const mjData* d, mjtNum f[3]) {
  f[0] = f[1] = f[2] = 0;
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_gaintype[i] != mjGAIN_FIXED || m->actuator_biastype[i] != mjBIAS_NONE) return 0;
    mjtNum input;
    if (m->actuator_dyntype[i] == mjDYN_NONE) {
      input = d->ctrl[m->actuator_ctrladr[i]];
      if (m->actuator_ctrllimited[i]) {
        const mjtNum* range = m->actuator_ctrlrange + 2 * i;
        input = input < range[0] ? range[0] : (input > range[1] ? range[1] : input);
      }
    } else if (m->actuator_dyntype[i] == mjDYN_FILTER || m->actuator_dyntype[i] == mjDYN_FILTEREXACT) {
      if (m->actuator_actearly[i]) return 0;
      input = d->act[m->actuator_actadr[i] + m->actuator_actnum[i] - 1];
    } else {
      return 0;
    }
    mjtNum force = m->actuator_gainprm[i * mjNGAIN] * input;
    if (m->actuator_forcelimited[i]) {
      const mjtNum* range = m->actuator_forcerange + 2 * i;
      force = force < range[0] ? range[0] : (force > range[1] ? range[1] : force);
    }
    int row = m->actuator_outadr[i];
    int adr = d->moment_rowadr[row];
    for (int k = 0; k < d->moment_rownnz[row]; k++) {
      int dof = d->moment_colind[adr + k];
      if (dof < 3) f[dof] += d->actuator_moment[adr + k] * force;
    }
  }
  return 1;
}

static void auv_mj_passive(const mjModel* m, mjData* d) {
  if (m->nnumeric < 1 || m->numeric_size[0] != AUV_MJ_NPARAM || m->nv < 3 || m->nuserdata < 3) return;
  const mjtNum* p = m->numeric_data + m->numeric_adr[0];
  if (p[0] != AUV_MJ_MAGIC || p[1] == 0) return;

  const mjtNum a_x = p[2], a_y = p[3];
  const mjtNum X_u = p[4], X_uu = p[5], Y_v = p[6], Y_vv = p[7], N_r = p[8], N_rr = p[9];
  const int body = (int)p[10];
  const mjtNum mass = m->body_mass[body];              /* rigid mass m          [kg]    */
  const mjtNum inertia = m->body_inertia[3 * body + 2]  /* I_z + armature (a_r) [kg m^2] */
                         + m->dof_armature[2];

  /* state: world velocities -> body frame (R(psi)^T) */
  const mjtNum psi = d->qpos[2], c = cos(psi), s = sin(psi);
  const mjtNum xd = d->qvel[0], yd = d->qvel[1], r = d->qvel[2];
  const mjtNum u = c * xd + s * yd, v = -s * xd + c * yd;
  /* current (opt.wind, world) in the body frame, and the relative velocity */
  const mjtNum u_c = c * m->opt.wind[0] + s * m->opt.wind[1];
  const mjtNum v_c = -s * m->opt.wind[0] + c * m->opt.wind[1];
  const mjtNum u_r = u - u_c, v_r = v - v_c;

  /* every generalized force MuJoCo applies on its own, world frame: actuators, fluid (C_A), user */
  mjtNum f_act[3];
  if (!actuator_force(m, d, f_act)) return;
  mjtNum fw[3];
  for (int i = 0; i < 3; i++) fw[i] = f_act[i] + d->qfrc_fluid[i] + d->qfrc_applied[i];
  fw[0] += d->xfrc_applied[6 * body + 0];  /* body origin = CoM = joint origin: J^T is identity */
  fw[1] += d->xfrc_applied[6 * body + 1];
  fw[2] += d->xfrc_applied[6 * body + 5];
  /* ... in the body frame */
  const mjtNum X_mj = c * fw[0] + s * fw[1], Y_mj = -s * fw[0] + c * fw[1], N_mj = fw[2];

  /* forces this callback adds: damping on the relative velocity, and the disturbance tau_E */
  const mjtNum X_h = -(X_u + X_uu * fabs(u_r)) * u_r + d->userdata[0];
  const mjtNum Y_h = -(Y_v + Y_vv * fabs(v_r)) * v_r + d->userdata[1];
  const mjtNum N_h = -(N_r + N_rr * fabs(r)) * r + d->userdata[2];

  /* body accelerations of the full model (algebraic elimination of nu_dot):
   *   (m + a_x) u_dot = X + m r v + a_x r v_c        (C_RB; M_A d/dt(current in body frame))
   *   (m + a_y) v_dot = Y - m r u - a_y r u_c
   *   (I_z + a_r) r_dot = N                           (Munk moment (a_x - a_y) u_r v_r is in N_mj) */
  const mjtNum du = (X_mj + X_h + mass * r * v + a_x * r * v_c) / (mass + a_x);
  const mjtNum dv = (Y_mj + Y_h - mass * r * u - a_y * r * u_c) / (mass + a_y);
  const mjtNum dr = (N_mj + N_h) / inertia;

  /* the force that makes MuJoCo's rigid body (diag(m, m, I_z + a_r) in world coordinates) produce
   * those accelerations: body frame  m (u_dot - r v) - X_mj,  m (v_dot + r u) - Y_mj,  I r_dot - N_mj */
  const mjtNum X_add = mass * (du - r * v) - X_mj;
  const mjtNum Y_add = mass * (dv + r * u) - Y_mj;
  const mjtNum N_add = inertia * dr - N_mj;
  d->qfrc_passive[0] += c * X_add - s * Y_add;
  d->qfrc_passive[1] += s * X_add + c * Y_add;
  d->qfrc_passive[2] += N_add;
}

/* ---- Python module: exposes the callback's address and the layout constants ---- */

static struct PyModuleDef hydro_module = {PyModuleDef_HEAD_INIT, "_hydro",
                                          "Native mjcb_passive callback of auv-mj (see _hydro.c).",
                                          -1, NULL};

PyMODINIT_FUNC PyInit__hydro(void) {
  PyObject* mod = PyModule_Create(&hydro_module);
  if (!mod) return NULL;
  PyModule_AddObject(mod, "passive_address", PyLong_FromVoidPtr((void*)&auv_mj_passive));
  PyModule_AddObject(mod, "MAGIC", PyFloat_FromDouble(AUV_MJ_MAGIC));
  PyModule_AddIntConstant(mod, "NPARAM", AUV_MJ_NPARAM);
  return mod;
}
