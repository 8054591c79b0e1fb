// VisitFields: each Options struct names its fields once.
//
// An Options struct lists every field, in one fixed order, in a member
//
//   template <class V> void VisitFields(V& v) {
//     v("population_size", population_size);
//     v("bounds_handling", bounds_handling);
//     v("range_guard", range_guard, base::FieldRole::kUnbound);  // why: at the field
//   }
//
// so that what must see every field (the checkpoint binding hash of
// core/pipeline/refiner_checkpoint.cc; the `--params` keys of the CLI,
// client/cli/params.cc, which are the fields' dotted paths) is one visitor
// instead of a hand-kept copy of the list that drifts when a field is added. A visitor is called as
// v(name, field) or v(name, field, role); a field that has VisitFields of its
// own (a nested Options struct) is the visitor's to recurse into
// (HasVisitFields). VisitFields is not const: visit a copy of a const value.
#ifndef MOCAP_CORE_BASE_FIELD_VISITOR_H_
#define MOCAP_CORE_BASE_FIELD_VISITOR_H_

#include <type_traits>
#include <utility>

namespace mocap::base {

// What the checkpoint binding makes of a field.
enum class FieldRole {
  kBound,    // in the binding: a checkpoint restores only where it is equal
  kUnbound,  // left out of the binding (the field's comment says why)
};

// A visitor that does nothing, for HasVisitFields.
struct IgnoreFields {
  template <typename T>
  void operator()(const char*, T&, FieldRole = FieldRole::kBound) {}
};

// Whether T lists its fields (has VisitFields).
template <typename T, typename = void>
struct HasVisitFields : std::false_type {};
template <typename T>
struct HasVisitFields<
    T, std::void_t<decltype(std::declval<T&>().VisitFields(std::declval<IgnoreFields&>()))>>
    : std::true_type {};

}  // namespace mocap::base

#endif  // MOCAP_CORE_BASE_FIELD_VISITOR_H_
