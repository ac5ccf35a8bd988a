// A SUNDIALS CVODE reference for the point-mass ODE m dv/dt = F − c v, in its own process.
// Why a separate executable: Simbody 3.7's libSimTKmath exports an old copy of SUNDIALS' N_Vector
// functions (N_VClone, N_VLinearSum, ...), which interpose on CVODE's own in any binary that links
// both, and CVODE then crashes. This program links CVODE only.
//
// stdin: m c dt steps x y vx vy, then `steps` lines "Fx Fy" (force held over each control period).
// stdout: one line "x y vx vy" per control step, at 17 significant digits.
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <cstdio>

namespace {
struct Data {
  double m, c, F[2];
};
int rhs(sunrealtype, N_Vector y, N_Vector ydot, void* user) {
  const auto* d = static_cast<Data*>(user);
  const double* s = N_VGetArrayPointer(y);
  double* ds = N_VGetArrayPointer(ydot);
  for (int i = 0; i < 2; ++i) {
    ds[i] = s[2 + i];
    ds[2 + i] = (d->F[i] - d->c * s[2 + i]) / d->m;
  }
  return 0;
}
}  // namespace

int main() {
  Data d{};
  double dt;
  int steps;
  double s0[4];
  if (std::scanf("%lf %lf %lf %d %lf %lf %lf %lf", &d.m, &d.c, &dt, &steps, &s0[0], &s0[1], &s0[2], &s0[3]) != 8) {
    std::fprintf(stderr, "cvode_point_mass: expected 'm c dt steps x y vx vy' on stdin\n");
    return 2;
  }
  SUNContext ctx;
  if (SUNContext_Create(nullptr, &ctx) != 0) return 1;
  N_Vector y = N_VNew_Serial(4, ctx);
  for (int i = 0; i < 4; ++i) N_VGetArrayPointer(y)[i] = s0[i];
  // The ODE is not stiff: Adams–Moulton with a fixed-point iteration needs no linear solver.
  void* mem = CVodeCreate(CV_ADAMS, ctx);
  SUNNonlinearSolver nls = SUNNonlinSol_FixedPoint(y, 0, ctx);
  if (CVodeInit(mem, rhs, 0.0, y) != CV_SUCCESS || CVodeSStolerances(mem, 1e-13, 1e-14) != CV_SUCCESS ||
      CVodeSetUserData(mem, &d) != CV_SUCCESS || CVodeSetMaxNumSteps(mem, 1000000) != CV_SUCCESS ||
      CVodeSetNonlinearSolver(mem, nls) != CV_SUCCESS)
    return 1;
  double t = 0;
  for (int k = 0; k < steps; ++k) {
    if (std::scanf("%lf %lf", &d.F[0], &d.F[1]) != 2) {
      std::fprintf(stderr, "cvode_point_mass: expected %d force lines\n", steps);
      return 2;
    }
    // The force jumps at each control step: restart the multistep method there.
    const double tout = (k + 1) * dt;
    if (CVodeReInit(mem, t, y) != CV_SUCCESS || CVodeSetStopTime(mem, tout) != CV_SUCCESS) return 1;
    if (CVode(mem, tout, y, &t, CV_NORMAL) < 0) return 1;
    const double* s = N_VGetArrayPointer(y);
    std::printf("%.17g %.17g %.17g %.17g\n", s[0], s[1], s[2], s[3]);
  }
  CVodeFree(&mem);
  SUNNonlinSolFree(nls);
  N_VDestroy(y);
  SUNContext_Free(&ctx);
  return 0;
}
