#include "kitt/controller/reference.hpp"

#include <algorithm>
#include <cmath>

namespace kitt::controller {

double PrimitiveTrajectory::duration() const {
  return position.size() < 2 ? 0.0 : static_cast<double>(position.size() - 1) * sample_period;
}

void sampleHermite(const PrimitiveTrajectory& traj, double t, core::Vector3& x, core::Vector3& v) {
  const size_t n = traj.position.size();
  const double h = traj.sample_period;
  if (!(t > 0.0)) {
    x = traj.position.front();
    v = traj.velocity.front();
    return;
  }
  if (t >= traj.duration()) {
    x = traj.position.back();
    v.setZero();
    return;
  }
  size_t k = static_cast<size_t>(t / h);
  if (k >= n - 1) k = n - 2;
  const double u = std::clamp((t - static_cast<double>(k) * h) / h, 0.0, 1.0);
  const double u2 = u * u;
  const double u3 = u2 * u;
  // Cubic Hermite basis on [t_k, t_k + h] and their derivatives with respect to u.
  const double h00 = 2 * u3 - 3 * u2 + 1;
  const double h10 = u3 - 2 * u2 + u;
  const double h01 = -2 * u3 + 3 * u2;
  const double h11 = u3 - u2;
  const double d00 = 6 * u2 - 6 * u;
  const double d10 = 3 * u2 - 4 * u + 1;
  const double d01 = -6 * u2 + 6 * u;
  const double d11 = 3 * u2 - 2 * u;
  const core::Vector3& p0 = traj.position[k];
  const core::Vector3& p1 = traj.position[k + 1];
  const core::Vector3& v0 = traj.velocity[k];
  const core::Vector3& v1 = traj.velocity[k + 1];
  x = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1;
  v = (d00 * p0 + d10 * h * v0 + d01 * p1 + d11 * h * v1) / h;
}

void quinticScaling(double t, double T, double& s, double& s_dot) {
  const double u = std::clamp(t / T, 0.0, 1.0);
  const double u2 = u * u;
  s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2);
  s_dot = (u <= 0.0 || u >= 1.0) ? 0.0 : 30.0 * u2 * (1.0 - u) * (1.0 - u) / T;
}

}  // namespace kitt::controller
