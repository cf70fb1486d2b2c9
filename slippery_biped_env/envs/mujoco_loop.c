/* The MuJoCo backend's blocks, in C: one call per control period.
 *
 * This is MujocoBackend._block (mujoco_backend.py), operation for operation and in the same
 * order, so that both give the same numbers bit for bit: the friction under each foot, mj_step1,
 * the contacts, modes and touchdowns at the block's start, the reference sample (the CasADi
 * functions of ReferenceTorque, generated into this file above this code as REFERENCE_0 and
 * REFERENCE_1, one per stance leg), mj_step2 and the rest of the sample interval, the finiteness
 * checks and the running totals. Python keeps the state between periods (LoopState) and turns
 * the event records into the report's events.
 */
#include <math.h>
#include <mujoco/mujoco.h>

enum { STICK = 0, SLIP = 1, FLIGHT = 2 };
enum { TOUCHDOWN = 0, CONTACT = 1, LIFTOFF = 2, MODE = 3 };

typedef struct {
  int stance;
  int contact[2];
  int modes[2];
  int since_sample; /* -1: before the first sample */
  int torque_stance; /* -1: before the first mj_step */
  int steps; /* touchdowns that were steps, this call */
  int events; /* event records written, this call */
  double left_ground_s[2];
  double forces[4]; /* (lambda_x, lambda_z) of each foot */
  double reference_motor[NU];
  double reference_raw[NU];
  double totals[4]; /* motor work, positive work, friction work, slip distance */
} LoopState;

typedef struct {
  int floor;
  int foot_geoms[2];
  int foot_sites[2];
  int steps_per_sample;
  int resample_at_impact;
  int actuated_dofs[NU];
  int orders[2][NU]; /* each stance foot's actuators, in its stance order */
  int patches;
  double reach_m;
  double slip_speed_mps;
  double min_swing_s;
  double timestep_s;
  double stance_low[2][NU];
  double stance_high[2][NU];
  double default_mu;
  const double* patch_bounds; /* (start, end, mu) per patch */
} LoopConfig;

typedef struct {
  double time;
  int kind;
  int foot;
  int before;
  int after;
} EventRecord;

static double mu_at(const LoopConfig* c, double x) {
  for (int i = 0; i < c->patches; i++) {
    const double* p = c->patch_bounds + 3 * i;
    if (p[0] <= x && x < p[1]) return p[2];
  }
  return c->default_mu;
}

static void record(LoopState* s, EventRecord* events, int capacity, double time, int kind, int foot,
                   int before, int after) {
  if (s->events < capacity) {
    EventRecord* e = events + s->events;
    e->time = time;
    e->kind = kind;
    e->foot = foot;
    e->before = before;
    e->after = after;
  }
  s->events++;
}

/* MujocoBackend._read_contacts: flags, edges and modes; each foot's horizontal velocity. */
static void read_contacts(const mjModel* m, mjData* d, const LoopConfig* c, LoopState* s,
                          EventRecord* events, int capacity, double speed[2]) {
  int contact[2] = {0, 0};
  for (int i = 0; i < d->ncon; i++) {
    int a = d->contact[i].geom[0], b = d->contact[i].geom[1];
    if ((a == c->floor || b == c->floor) && d->contact[i].dist <= c->reach_m) {
      int pair[2] = {a, b};
      for (int k = 0; k < 2; k++)
        for (int foot = 0; foot < 2; foot++)
          if (pair[k] == c->foot_geoms[foot]) contact[foot] = 1;
    }
  }
  mjtNum velocity[6];
  for (int foot = 0; foot < 2; foot++) {
    mj_objectVelocity(m, d, mjOBJ_SITE, c->foot_sites[foot], velocity, 0);
    speed[foot] = velocity[3];
  }
  double time = d->time;
  if (contact[0] != s->contact[0] || contact[1] != s->contact[1]) {
    for (int foot = 0; foot < 2; foot++) {
      if (contact[foot] && !s->contact[foot]) {
        int swung = time - s->left_ground_s[foot] >= c->min_swing_s;
        if (foot != s->stance && swung) {
          s->steps++;
          record(s, events, capacity, time, TOUCHDOWN, foot, 0, 0);
          s->stance = foot;
        } else {
          record(s, events, capacity, time, CONTACT, foot, 0, 0);
        }
      } else if (s->contact[foot] && !contact[foot]) {
        s->left_ground_s[foot] = time;
        record(s, events, capacity, time, LIFTOFF, foot, 0, 0);
      }
    }
    s->contact[0] = contact[0];
    s->contact[1] = contact[1];
  }
  for (int foot = 0; foot < 2; foot++) {
    int mode = !contact[foot] ? FLIGHT : (fabs(speed[foot]) > c->slip_speed_mps ? SLIP : STICK);
    int before = s->modes[foot];
    if (mode != before) {
      if (mode != FLIGHT && before != FLIGHT)
        record(s, events, capacity, time, MODE, foot, before, mode);
      s->modes[foot] = mode;
    }
  }
}

/* MujocoBackend._contact_forces: the floor's force on each foot, world (x, z). */
static void contact_forces(const mjModel* m, const mjData* d, const LoopConfig* c,
                           double forces[4]) {
  for (int k = 0; k < 4; k++) forces[k] = 0.0;
  mjtNum force[6];
  for (int i = 0; i < d->ncon; i++) {
    int a = d->contact[i].geom[0], b = d->contact[i].geom[1];
    if (a != c->floor && b != c->floor) continue;
    int other = a == c->floor ? b : a, foot = -1;
    for (int f = 0; f < 2; f++)
      if (c->foot_geoms[f] == other) foot = f;
    if (foot < 0) continue;
    mj_contactForce(m, d, i, force);
    const mjtNum* frame = d->contact[i].frame;
    double normal = force[0], tangent = force[1], binormal = force[2];
    double x = frame[0] * normal + frame[3] * tangent + frame[6] * binormal;
    double z = frame[2] * normal + frame[5] * tangent + frame[8] * binormal;
    if (a != c->floor) {
      x = -x;
      z = -z;
    }
    forces[2 * foot] += x;
    forces[2 * foot + 1] += z;
  }
}

static double clip(double value, double low, double high) {
  /* np.minimum(np.maximum(value, low), high) */
  double raised = value < low ? low : value;
  return raised > high ? high : raised;
}

static int reference(int stance, const double* q, const double* qd, const double* parameters,
                     double mu, double sigma, double mode, double* torque) {
  const double* arg[REFERENCE_ARGS] = {q, qd, parameters, &mu, &sigma, &mode};
  double* res[REFERENCE_RESULTS] = {torque};
  casadi_int iw[REFERENCE_IW > 0 ? REFERENCE_IW : 1];
  double w[REFERENCE_W > 0 ? REFERENCE_W : 1];
  return stance == 0 ? REFERENCE_0(arg, res, iw, w, 0) : REFERENCE_1(arg, res, iw, w, 0);
}

/* One block (MujocoBackend._block); returns the mj_steps taken, 0 on a non-finite state. */
static int block(mjModel* m, mjData* d, const LoopConfig* c, LoopState* s,
                 const double* held, const double* parameters, int steps_left,
                 EventRecord* events, int capacity) {
  if (c->patches)
    for (int foot = 0; foot < 2; foot++)
      m->geom_friction[3 * c->foot_geoms[foot]] =
          mu_at(c, d->site_xpos[3 * c->foot_sites[foot]]);
  mj_step1(m, d);
  int stance_before = s->stance;
  double speed[2];
  read_contacts(m, d, c, s, events, capacity, speed);
  int stance = s->stance;
  const int* order = c->orders[stance];
  int since = s->since_sample;
  int continuous = c->steps_per_sample == 0; /* no sample clock: a sample every mj_step */
  int sample = continuous || since < 0 || since >= c->steps_per_sample ||
               (c->resample_at_impact && stance != stance_before);
  if (sample) {
    double mu = m->geom_friction[3 * c->foot_geoms[stance]];
    double sigma = speed[stance] >= 0 ? 1.0 : -1.0;
    double torque[NU];
    if (reference(stance, d->qpos, d->qvel, parameters, mu, sigma, (double)s->modes[stance],
                  torque))
      return 0;
    for (int j = 0; j < NU; j++) {
      double low = c->stance_low[stance][j], high = c->stance_high[stance][j];
      s->reference_motor[order[j]] = clip(torque[j], low, high);
      s->reference_raw[order[j]] = torque[j];
      /* held in stance order when continuous, per motor when sampled */
      double input = continuous ? held[j] : held[order[j]];
      d->ctrl[order[j]] = clip(torque[j] + input, low, high);
    }
    since = 0;
  }
  int steps = continuous ? 1 : c->steps_per_sample - since;
  if (steps > steps_left) steps = steps_left;
  s->since_sample = since + steps;
  s->torque_stance = stance;
  double joint_velocity[NU];
  for (int j = 0; j < NU; j++) joint_velocity[j] = d->qvel[c->actuated_dofs[j]];
  mj_step2(m, d);
  for (int k = 1; k < steps; k++) mj_step(m, d);
  double sum = 0.0;
  for (int i = 0; i < m->nq; i++) sum += d->qpos[i];
  for (int i = 0; i < m->nv; i++) sum += d->qvel[i];
  if (!isfinite(sum)) return 0;
  if (d->warning[mjWARN_BADQACC].number > 0) return 0;
  double dt = c->timestep_s * steps;
  double motor_power = 0.0, positive_power = 0.0;
  for (int j = 0; j < NU; j++) {
    double power = d->ctrl[j] * joint_velocity[j];
    motor_power += power;
    positive_power += 0.0 > power ? 0.0 : power; /* max(power, 0.0) */
  }
  s->totals[0] += motor_power * dt;
  s->totals[1] += positive_power * dt;
  if (d->ncon) {
    double forces[4];
    contact_forces(m, d, c, forces);
    for (int foot = 0; foot < 2; foot++) {
      if (s->contact[foot]) {
        s->totals[2] += fabs(forces[2 * foot] * speed[foot]) * dt;
        if (s->modes[foot] == SLIP) s->totals[3] += fabs(speed[foot]) * dt;
      }
    }
    for (int k = 0; k < 4; k++) s->forces[k] = forces[k];
  } else {
    for (int k = 0; k < 4; k++) s->forces[k] = 0.0;
  }
  return steps;
}

/* Blocks until ``steps`` mj_steps are taken; returns 0, or 1 at a non-finite state. */
int advance_blocks(mjModel* m, mjData* d, const LoopConfig* c, LoopState* s,
                   const double* held, const double* parameters, int steps, EventRecord* events,
                   int capacity) {
  s->steps = 0;
  s->events = 0;
  while (steps > 0) {
    int taken = block(m, d, c, s, held, parameters, steps, events, capacity);
    if (!taken) return 1;
    steps -= taken;
  }
  return 0;
}
