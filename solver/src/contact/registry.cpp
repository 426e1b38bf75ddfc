#include "contact/registry.h"

#include <fmt/format.h>

#include "drumlab/solver/dem.h"

namespace drumlab::solver {

namespace {

template <class F>
auto WithList(ContactModelKind kind, F&& f) {
  switch (kind) {
    case ContactModelKind::kNormal:
      return f(contact::NormalModels{});
    case ContactModelKind::kDamping:
      return f(contact::DampingModels{});
    case ContactModelKind::kFriction:
      return f(contact::FrictionModels{});
    case ContactModelKind::kRolling:
      return f(contact::RollingModels{});
    case ContactModelKind::kRollingLeverArm:
      break;
  }
  return f(contact::LeverArms{});
}

}  // namespace

const char* ContactModelKey(ContactModelKind kind) {
  switch (kind) {
    case ContactModelKind::kNormal:
      return "normal";
    case ContactModelKind::kDamping:
      return "damping";
    case ContactModelKind::kFriction:
      return "friction";
    case ContactModelKind::kRolling:
      return "rolling";
    case ContactModelKind::kRollingLeverArm:
      break;
  }
  return "rolling_lever_arm";
}

std::vector<std::string> ContactModelNames(ContactModelKind kind) {
  return WithList(kind, [](auto list) { return decltype(list)::Names(); });
}

std::string CheckContactModelName(ContactModelKind kind, const std::string& name) {
  const std::size_t index = WithList(kind, [&](auto list) { return decltype(list)::IndexOf(name); });
  const std::size_t size = WithList(kind, [](auto list) { return decltype(list)::kSize; });
  if (index < size) return {};
  std::string known;
  for (const std::string& n : ContactModelNames(kind)) known += (known.empty() ? "\"" : ", \"") + n + "\"";
  return fmt::format("contact.{}: unknown model \"{}\" (known: {})", ContactModelKey(kind), name, known);
}

namespace contact {

bool ResolveContactModel(const ContactModelChoice& names, ResolvedContactModel* out, std::string* reason) {
  const std::pair<ContactModelKind, const std::string*> wanted[] = {
      {ContactModelKind::kNormal, &names.normal},
      {ContactModelKind::kDamping, &names.damping},
      {ContactModelKind::kFriction, &names.friction},
      {ContactModelKind::kRolling, &names.rolling},
      {ContactModelKind::kRollingLeverArm, &names.rolling_lever_arm}};
  for (const auto& [kind, name] : wanted) {
    std::string why = CheckContactModelName(kind, *name);
    if (!why.empty()) {
      if (reason != nullptr) *reason = std::move(why);
      return false;
    }
  }
  out->normal = NormalModels::IndexOf(names.normal);
  out->damping = DampingModels::IndexOf(names.damping);
  out->friction = FrictionModels::IndexOf(names.friction);
  out->rolling = RollingModels::IndexOf(names.rolling);
  out->lever = LeverArms::IndexOf(names.rolling_lever_arm);
  return true;
}

double DampingCoefficient(const ResolvedContactModel& r, double restitution) {
  double value = 0.0;
  DampingModels::With(r.damping, [&]<class D>() { value = D::Coefficient(restitution); });
  return value;
}

TimeStepLimits NormalTimeStepLimits(const ResolvedContactModel& r, const TimeStepInput& in) {
  TimeStepLimits lim;
  NormalModels::With(r.normal, [&]<class N>() { lim = N::Limits(in); });
  return lim;
}

}  // namespace contact
}  // namespace drumlab::solver
