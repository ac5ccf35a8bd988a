// Retrace targets (paper eq. 7, A.2) and traces c_k.
#include "agent/retrace.h"
#include "agent/config_check.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "agent/replay_buffer.h"

namespace skillspace::agent {
namespace {

void requireLength(const char* name, Eigen::Index got, Eigen::Index want) {
  if (got != want) {
    std::ostringstream msg;
    msg << "calcRetraceTargets: " << name << " has " << got << " entries, expected " << want;
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace

void RetraceConfig::validate() const {
  checkConfigRanges(*this, "retrace");
}

void calcTraces(const Eigen::Ref<const Eigen::VectorXf>& log_pi, const Eigen::Ref<const Eigen::VectorXf>& log_b_u,
                const Eigen::Ref<const Eigen::VectorXf>& log_p_z, const Eigen::Ref<const Eigen::VectorXf>& log_b_z,
                bool z_ratio, Eigen::Ref<Eigen::VectorXf> c) {
  const Eigen::Index n = log_pi.size();
  if (log_b_u.size() != n || c.size() != n || (z_ratio && (log_p_z.size() != n || log_b_z.size() != n))) {
    throw std::invalid_argument("calcTraces: all inputs must have the same length");
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    // log ρ_k = log π − log b [+ log p(z|t) − log b(z|t)];  c_k = min(1, ρ_k) = exp(min(0, log ρ_k))
    double log_rho = static_cast<double>(log_pi(k)) - log_b_u(k);
    if (z_ratio) log_rho += static_cast<double>(log_p_z(k)) - log_b_z(k);
    c(k) = std::isnan(log_rho) ? static_cast<float>(log_rho) : static_cast<float>(std::exp(std::min(0.0, log_rho)));
  }
}

void calcRetraceTargets(int batch_size, int sequence_length, double gamma,
                        const Eigen::Ref<const Eigen::VectorXf>& r_hat,
                        const Eigen::Ref<const Eigen::VectorXf>& q_target,
                        const Eigen::Ref<const Eigen::VectorXf>& v_next,
                        const Eigen::Ref<const Eigen::VectorXf>& c,
                        const Eigen::Ref<const Eigen::VectorXf>& valid,
                        const Eigen::Ref<const Eigen::VectorXf>& terminal, Eigen::Ref<Eigen::VectorXf> q_ret) {
  if (batch_size < 1 || sequence_length < 1) {
    throw std::invalid_argument("calcRetraceTargets: need batch_size >= 1 and sequence_length >= 1");
  }
  const Eigen::Index BN = static_cast<Eigen::Index>(batch_size) * sequence_length;
  requireLength("r_hat", r_hat.size(), BN);
  requireLength("q_target", q_target.size(), BN);
  requireLength("v_next", v_next.size(), BN);
  requireLength("c", c.size(), BN);
  requireLength("valid", valid.size(), BN);
  requireLength("terminal", terminal.size(), BN);
  requireLength("q_ret", q_ret.size(), BN);

  for (int b = 0; b < batch_size; ++b) {
    const Eigen::Index base = static_cast<Eigen::Index>(b) * sequence_length;
    bool have_next = false;  // step j+1 is a valid step of this sequence
    double q_ret_next = 0.0;
    for (int j = sequence_length - 1; j >= 0; --j) {
      const Eigen::Index i = base + j;
      if (valid(i) == 0.0f) {
        q_ret(i) = 0.0f;
        have_next = false;
        continue;
      }
      double target;
      if (terminal(i) != 0.0f) {
        // after a true terminal the value is zero
        target = r_hat(i);
      } else if (!have_next) {
        // last valid step (sequence end or truncation): Q_ret_j = r̂_j + γ E_π Q'(s_{j+1},·)
        target = r_hat(i) + gamma * v_next(i);
      } else {
        // Q_ret_j = r̂_j + γ [E_π Q'(s_{j+1},·) + c_{j+1} (Q_ret_{j+1} − Q'(s_{j+1},a_{j+1}))]   (eq. 7)
        target = r_hat(i) + gamma * (v_next(i) + static_cast<double>(c(i + 1)) * (q_ret_next - q_target(i + 1)));
      }
      q_ret(i) = static_cast<float>(target);
      q_ret_next = target;
      have_next = true;
    }
  }
}

void calcRetraceTargets(const ReplayBatch& batch, double gamma, const Eigen::Ref<const Eigen::VectorXf>& r_hat,
                        const Eigen::Ref<const Eigen::VectorXf>& q_target,
                        const Eigen::Ref<const Eigen::VectorXf>& v_next,
                        const Eigen::Ref<const Eigen::VectorXf>& c, Eigen::Ref<Eigen::VectorXf> q_ret) {
  calcRetraceTargets(batch.batch_size, batch.sequence_length, gamma, r_hat, q_target, v_next, c, batch.valid,
                     batch.terminal, q_ret);
}

}  // namespace skillspace::agent
