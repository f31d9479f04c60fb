/* The MuJoCo reference of `make bench` (bench_mujoco.py): MuJoCo's own stepping of a model file, nothing else.
   The model is loaded from its MJCF file (elgen cosim's plant.xml), the state and the applied forces are set
   once, and mj_step runs nsteps times with qfrc_applied held; what elgen's C loop adds to this is its own
   cost (the controllers, the output). */
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

/* seconds for nsteps steps (mj_step only; loading excluded), or -1 with the reason in err */
double elgen_mujoco_hold(const char* xml, long nsteps, const double* qpos, const double* qvel, const double* tau,
                         double* qpos_end, char* err, int err_size) {
  mjModel* m = mj_loadXML(xml, NULL, err, err_size);
  if (!m) return -1.0;
  mjData* d = mj_makeData(m);
  if (!d) { mj_deleteModel(m); return -1.0; }
  memcpy(d->qpos, qpos, sizeof(double) * (size_t)m->nq);
  memcpy(d->qvel, qvel, sizeof(double) * (size_t)m->nv);
  memcpy(d->qfrc_applied, tau, sizeof(double) * (size_t)m->nv);
  mj_forward(m, d);
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (long k = 0; k < nsteps; ++k) mj_step(m, d);
  clock_gettime(CLOCK_MONOTONIC, &t1);
  memcpy(qpos_end, d->qpos, sizeof(double) * (size_t)m->nq);
  mj_deleteData(d);
  mj_deleteModel(m);
  return (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
}
