#include "contact/registry.h"

#include <fmt/format.h>

#include <algorithm>
#include <set>
#include <stdexcept>
#include <type_traits>

#include "drumlab/solver/dem.h"

namespace drumlab::solver {

namespace {

// Lists the fields of a model's Parameters (ContactModelParameterList).
struct ParameterCollector {
  ContactModelKind kind;
  std::string_view model;
  std::vector<ContactModelParameter>* out;
  template <class T, class... Checks>
  void Field(std::string_view key, T& value, std::string_view doc, Checks&&... checks) {
    static_assert(std::is_same_v<T, double>, "a contact model's parameters are doubles (ContactModelParameters)");
    std::vector<config::Checker> all{config::Checker(checks)...};
    config::Checker check = [all](double x) {
      for (const config::Checker& c : all) {
        std::string why = c(x);
        if (!why.empty()) return why;
      }
      return std::string();
    };
    out->push_back({kind, std::string(model), std::string(key), std::string(doc), value, std::move(check)});
  }
};

// Takes a model's parameters from the values by key, checking each; the first problem goes to
// *reason.
struct ParameterAssigner {
  const ContactModelParameters* values;
  std::string* reason;
  template <class T, class... Checks>
  void Field(std::string_view key, T& field, std::string_view, Checks&&... checks) {
    const auto it = values->find(std::string(key));
    if (it == values->end()) return;
    field = it->second;
    std::string why;
    ((why.empty() ? void(why = checks(field)) : void()), ...);
    if (!why.empty() && reason->empty()) *reason = fmt::format("contact.{}: {}", key, why);
  }
};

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

const std::vector<ContactModelParameter>& ContactModelParameterList() {
  static const std::vector<ContactModelParameter> list = [] {
    std::vector<ContactModelParameter> out;
    contact::ForEachModel([&]<class M>(ContactModelKind kind) {
      contact::ParametersOf<M> defaults;
      ParameterCollector collector{kind, M::kName, &out};
      defaults.Visit(collector);
    });
    // Two models may not claim one key: the config could not tell whose value it is.
    std::set<std::string> keys;
    for (const ContactModelParameter& p : out)
      if (!keys.insert(p.key).second)
        throw std::logic_error("contact model parameter `" + p.key + "` is declared twice (" + p.model + ")");
    return out;
  }();
  return list;
}

ContactModelParameters DefaultContactModelParameters() {
  ContactModelParameters values;
  for (const ContactModelParameter& p : ContactModelParameterList()) values[p.key] = p.default_value;
  return values;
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
  const std::vector<ContactModelParameter>& known = ContactModelParameterList();
  for (const auto& [key, value] : names.parameters) {
    if (std::any_of(known.begin(), known.end(), [&](const ContactModelParameter& p) { return p.key == key; }))
      continue;
    std::string list;
    for (const ContactModelParameter& p : known) list += (list.empty() ? "" : ", ") + p.key + " (" + p.model + ")";
    if (reason != nullptr)
      *reason = fmt::format("contact.{}: no contact model has this parameter (known: {})", key, list);
    return false;
  }
  ModelParameters parameters;
  std::string why;
  ForEachModel([&]<class M>(ContactModelKind) {
    ParameterAssigner assign{&names.parameters, &why};
    parameters.Of<M>().Visit(assign);
  });
  if (!why.empty()) {
    if (reason != nullptr) *reason = std::move(why);
    return false;
  }
  out->normal = NormalModels::IndexOf(names.normal);
  out->damping = DampingModels::IndexOf(names.damping);
  out->friction = FrictionModels::IndexOf(names.friction);
  out->rolling = RollingModels::IndexOf(names.rolling);
  out->lever = LeverArms::IndexOf(names.rolling_lever_arm);
  out->parameters = parameters;
  return true;
}

double DampingCoefficient(const ResolvedContactModel& r, double restitution) {
  double value = 0.0;
  DampingModels::With(r.damping, [&]<class D>() { value = MakeModel<D>(r.parameters).Coefficient(restitution); });
  return value;
}

TimeStepLimits NormalTimeStepLimits(const ResolvedContactModel& r, const TimeStepInput& in) {
  TimeStepLimits lim;
  NormalModels::With(r.normal, [&]<class N>() { lim = MakeModel<N>(r.parameters).Limits(in); });
  return lim;
}

}  // namespace contact
}  // namespace drumlab::solver
