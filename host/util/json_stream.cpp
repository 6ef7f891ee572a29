#include "host/util/json_stream.h"

#include <set>

namespace dg {

namespace {

// RFC 6901: "~" is "~0" and "/" is "~1" in a reference token.
std::string pointer_token(const std::string& key) {
  std::string t;
  for (char c : key) {
    if (c == '~') t += "~0";
    else if (c == '/') t += "~1";
    else t += c;
  }
  return t;
}

// nlohmann's pretty printer, container by container: "{\n", each member at depth + 1 as
// `"key": value`, ",\n" between them, "\n" and the closing bracket at depth; "{}" and "[]" when
// empty. Scalars are written by dump() itself, so numbers and strings are its text.
class Writer {
 public:
  Writer(std::ostream& out, int indent, const DeferredArrays& arrays) : out_(out), indent_(indent), arrays_(arrays) {
    for (const auto& entry : arrays) {
      const std::string& p = entry.first;
      for (size_t at = p.find('/', 1); at != std::string::npos; at = p.find('/', at + 1)) prefixes_.insert(p.substr(0, at));
      prefixes_.insert("");
    }
  }
  // `pointer` is the value's JSON pointer where a deferred array may lie at or below it, else null.
  void value(const nlohmann::json& v, int depth, const std::string* pointer) {
    if (pointer) {
      if (auto it = arrays_.find(*pointer); it != arrays_.end()) return numbers(it->second, depth);
      if (!prefixes_.count(*pointer)) pointer = nullptr;
    }
    if (v.is_object()) {
      if (v.empty()) return void(out_ << "{}");
      out_ << "{\n";
      size_t i = 0;
      for (auto it = v.begin(); it != v.end(); ++it, ++i) {
        pad(depth + 1);
        out_ << nlohmann::json(it.key()).dump() << ": ";
        element(it.value(), depth + 1, pointer, [&] { return pointer_token(it.key()); });
        out_ << (i + 1 < v.size() ? ",\n" : "\n");
      }
      pad(depth);
      out_ << '}';
    } else if (v.is_array()) {
      if (v.empty()) return void(out_ << "[]");
      out_ << "[\n";
      for (size_t i = 0; i < v.size(); ++i) {
        pad(depth + 1);
        element(v[i], depth + 1, pointer, [i] { return std::to_string(i); });
        out_ << (i + 1 < v.size() ? ",\n" : "\n");
      }
      pad(depth);
      out_ << ']';
    } else {
      out_ << v.dump();
    }
  }

 private:
  // A member or element, its pointer (the container's and its `token`) made only where it matters.
  template <class Token>
  void element(const nlohmann::json& v, int depth, const std::string* container, Token token) {
    if (!container) return value(v, depth, nullptr);
    const std::string pointer = *container + "/" + token();
    value(v, depth, &pointer);
  }
  void numbers(const NumberSource& source, int depth) {
    size_t count = 0;
    source([&](double x) {
      out_ << (count++ == 0 ? "[\n" : ",\n");
      pad(depth + 1);
      out_ << nlohmann::json(x).dump();
    });
    if (count == 0) return void(out_ << "[]");
    out_ << '\n';
    pad(depth);
    out_ << ']';
  }
  void pad(int depth) {
    for (int k = 0; k < depth * indent_; ++k) out_.put(' ');
  }
  std::ostream& out_;
  int indent_;
  const DeferredArrays& arrays_;
  std::set<std::string> prefixes_;  // the pointers above a deferred array
};

}  // namespace

void place_array(nlohmann::json& doc, const std::string& pointer, NumberSource source, DeferredArrays* deferred,
                 const std::string& doc_at) {
  const nlohmann::json::json_pointer at(pointer);
  if (!deferred) {
    std::vector<double> values;
    source([&values](double x) { values.push_back(x); });
    doc[at] = values;
    return;
  }
  doc[at] = nullptr;
  (*deferred)[doc_at + pointer] = std::move(source);
}

void write_json(std::ostream& out, const nlohmann::json& doc, int indent, const DeferredArrays& arrays) {
  const std::string root;
  Writer(out, indent, arrays).value(doc, 0, arrays.empty() ? nullptr : &root);
}

}  // namespace dg
