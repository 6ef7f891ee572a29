// A JSON document written out as nlohmann's dump(indent) writes it, the same bytes, with some of
// its arrays of numbers not held as JSON values (16 B an element, plus their vector) but made
// only when the writer reaches them: a long dance's per-frame arrays, one at a time.
#pragma once
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

namespace dg {

// An array's numbers, in order: source(emit) calls emit(x) once for each, the same numbers at each
// call. The writer writes each as it comes, so not even the array is held.
using NumberSource = std::function<void(const std::function<void(double)>&)>;
// The values of a container (a vector, a BlockStore), widened to double; it must outlive the source.
template <class Container>
NumberSource numbers_of(const Container& c) {
  return [&c](const std::function<void(double)>& emit) {
    for (const auto& v : c) emit(static_cast<double>(v));
  };
}

// JSON pointer (RFC 6901, "/music/grid") -> the array's numbers, made when it is written. The
// document holds any value at that place (null, say); a pointer to no place in it is never written.
using DeferredArrays = std::map<std::string, NumberSource>;

// The numbers `source` gives, at `pointer` in `doc`: made now, or, with `deferred`, null there and
// `source` kept under `doc_at` + `pointer` (`doc_at`: where `doc` will sit in the written document).
void place_array(nlohmann::json& doc, const std::string& pointer, NumberSource source, DeferredArrays* deferred,
                 const std::string& doc_at = "");

// `doc` as doc.dump(indent) gives it, with each deferred array's numbers at its place.
void write_json(std::ostream& out, const nlohmann::json& doc, int indent, const DeferredArrays& arrays = {});

}  // namespace dg
