// Closed-form pieces of the contact law (Hertz-Mindlin, Thornton 2013 damping, Tsuji option)
// and the critical time steps. The contact sub-models that use them live in solver/src/contact/
// (one file each, docs/contact-models.md); the models a config may name are in contact_models.h.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_LAW_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_LAW_H_

namespace drumlab::solver {

// 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2.
double EffectiveYoung(double e1, double nu1, double e2, double nu2);
// 1/G* = (2 - nu1)/G1 + (2 - nu2)/G2 with G = E / (2 (1 + nu)).
double EffectiveShear(double e1, double nu1, double e2, double nu2);

// Thornton, Cummins & Cleary 2013 (Powder Technol. 233) fit of the damping ratio that gives the
// restitution e with a Hertz spring and c_n = 2 gamma sqrt(m* K_n), K_n = 2 E* sqrt(R* delta),
// no attraction: gamma = sqrt(1 / (1 - (1+e)^2 exp(alpha(e))) - 1), alpha = sum h_k e^k.
// e < 0.001 is clamped to 0.001; e > 0.999 gives 0.
double ThorntonGamma(double restitution);

// Tsuji-type coefficient (DEMLab ContactForceN_ViscoElasticNonlinear): the dashpot is
// eta sqrt(m* K_hz) delta^(1/4), K_hz = 4/3 E* sqrt(R*), eta = -2.2664 ln e / sqrt(ln^2 e + 10.1354).
double TsujiEta(double restitution);

// Rayleigh wave step pi R sqrt(rho/G) / (0.1631 nu + 0.8766).
double RayleighTimeStep(double radius_m, double density_kg_m3, double youngs_Pa, double poisson);

// Hertz impact of two bodies approaching at `speed_m_s` (elastic, no damping): maximum overlap
// (15 m* v^2 / (16 E* sqrt(R*)))^(2/5), maximum force, contact duration 2.87 (m*^2/(R* E*^2 v))^(1/5)
// and the stability step 2 sqrt(m* / K_n(delta_max)) of the tangent stiffness at the deepest point.
struct HertzImpact {
  double max_overlap_m = 0.0;
  double max_force_N = 0.0;
  double duration_s = 0.0;
  double stable_step_s = 0.0;
};
HertzImpact HertzImpactOf(double effective_young_Pa, double effective_radius_m, double effective_mass_kg,
                          double speed_m_s);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_LAW_H_
