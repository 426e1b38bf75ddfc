// The contact sub-models a configuration may name (keys of [contact]): normal elastic, damping,
// tangential friction, rolling resistance and its lever arm, and the parameters the models own.
// The names and the parameters come from the registry (solver/src/contact/registry.h);
// docs/contact-models.md says how to add a model.
#ifndef DRUMLAB_SOLVER_CONTACT_MODELS_H_
#define DRUMLAB_SOLVER_CONTACT_MODELS_H_

#include <map>
#include <string>
#include <vector>

#include "drumlab/core/config.h"

namespace drumlab::solver {

// The sub-model kinds, one config key each.
enum class ContactModelKind { kNormal, kDamping, kFriction, kRolling, kRollingLeverArm };

// The config key of a kind ("normal", "damping", "friction", "rolling", "rolling_lever_arm").
const char* ContactModelKey(ContactModelKind kind);
// Known names of a kind, in registry order (the first is not necessarily the default).
std::vector<std::string> ContactModelNames(ContactModelKind kind);
// "" when `name` is a known model of `kind`, else the reason: the key, the name and the known names.
std::string CheckContactModelName(ContactModelKind kind, const std::string& name);

// ---- the sub-models' own parameters ------------------------------------------------------------
// A model declares its parameters in its own header (a `Parameters` struct with `Visit`); they are
// keys of [contact] whatever model is chosen, so a config stays valid when the model changes.

// One parameter of a model: its key in [contact], the model that owns it, its doc, its default and
// its range check ("" or what is wrong with a value).
struct ContactModelParameter {
  ContactModelKind kind;
  std::string model;
  std::string key;
  std::string doc;
  double default_value;
  config::Checker check;
};
// Every model's parameters, in registry order (kind by kind, model by model).
const std::vector<ContactModelParameter>& ContactModelParameterList();

// Values of the models' parameters by key (e.g. "friction_decay_s_m"), as a config holds them.
using ContactModelParameters = std::map<std::string, double>;
// Every parameter at its default.
ContactModelParameters DefaultContactModelParameters();

// Visits the parameters of the models of `kind` as fields of the visitor's section ([contact]),
// with their docs and range checks: reading, writing and the configuration reference. A value
// missing from `values` is taken at its default.
template <class V>
void VisitContactModelParameters(V& v, ContactModelKind kind, ContactModelParameters& values) {
  for (const ContactModelParameter& p : ContactModelParameterList())
    if (p.kind == kind) v.Field(p.key, values.try_emplace(p.key, p.default_value).first->second, p.doc, p.check);
}

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_CONTACT_MODELS_H_
