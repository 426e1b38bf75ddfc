// Constants of one kind of contact (a material pair, or a particle material and a wall), built
// once from the materials and the pair coefficients and read by every sub-model.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_CONTACT_CONST_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_CONTACT_CONST_H_

namespace drumlab::solver::contact {

struct ContactConst {
  double e_star = 0.0;  // effective Young's modulus
  double g_star = 0.0;  // effective shear modulus
  double damp = 0.0;    // the damping model's coefficient of the restitution (Thornton gamma, Tsuji eta)
  double mu_s = 0.0, mu_d = 0.0, mu_r = 0.0;
  double share_i = 0.5;   // heat share of the first partner (particle i, or the particle at a wall)
  double ct_ratio = 0.0;  // c_t / c_n = sqrt(K_t / K_n) = sqrt(4 G* / E*)
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_CONTACT_CONST_H_
