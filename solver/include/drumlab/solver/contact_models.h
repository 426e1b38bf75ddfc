// The contact sub-models a configuration may name (keys of [contact]): normal elastic, damping,
// tangential friction, rolling resistance and its lever arm. The names come from the registry
// (solver/src/contact/registry.h); docs/contact-models.md says how to add a model.
#ifndef DRUMLAB_SOLVER_CONTACT_MODELS_H_
#define DRUMLAB_SOLVER_CONTACT_MODELS_H_

#include <string>
#include <vector>

namespace drumlab::solver {

// The sub-model kinds, one config key each.
enum class ContactModelKind { kNormal, kDamping, kFriction, kRolling, kRollingLeverArm };

// The config key of a kind ("normal", "damping", "friction", "rolling", "rolling_lever_arm").
const char* ContactModelKey(ContactModelKind kind);
// Known names of a kind, in registry order (the first is not necessarily the default).
std::vector<std::string> ContactModelNames(ContactModelKind kind);
// "" when `name` is a known model of `kind`, else the reason: the key, the name and the known names.
std::string CheckContactModelName(ContactModelKind kind, const std::string& name);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_CONTACT_MODELS_H_
