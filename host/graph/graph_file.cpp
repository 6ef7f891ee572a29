#include "host/graph/graph_file.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "host/util/error.h"
#include "host/util/atomic_file.h"

namespace dg {

namespace {

// A transition record on disk: from, to (uint32), duration (uint16), similarity (float).
constexpr size_t kTransitionRecordBytes = 4 + 4 + 2 + 4;
constexpr char kMagic[8] = {'D', 'G', 'R', 'A', 'P', 'H', '\r', '\n'};

struct Writer {
  std::string buf;
  template <class T>
  void put(const T& v) { buf.append(reinterpret_cast<const char*>(&v), sizeof v); }
  void str(const std::string& s) {
    put<uint32_t>(static_cast<uint32_t>(s.size()));
    buf += s;
  }
};

struct Reader {
  const std::string& buf;
  size_t pos = 0;
  std::string path;
  template <class T>
  T get() {
    if (pos + sizeof(T) > buf.size()) throw input_error(path + ": truncated motion-graph file");
    T v;
    std::memcpy(&v, buf.data() + pos, sizeof v);
    pos += sizeof v;
    return v;
  }
  std::string str() {
    const uint32_t n = get<uint32_t>();
    if (pos + n > buf.size()) throw input_error(path + ": truncated motion-graph file");
    std::string s = buf.substr(pos, n);
    pos += n;
    return s;
  }
};

// A number as text that reads back to the same double (the stored parameters are reloaded
// exactly, not to %g's six digits).
std::string exact_number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

nlohmann::json params_json(const MotionGraph& g) {
  GraphParams gp = g.params;
  MotionParams mp = g.motion_params;
  const ParamTable a = bind_params("graph", gp), b = bind_params("motion", mp);
  nlohmann::json j;
  for (auto& s : a.specs()) j["graph"][s.name] = a.get(s.name);
  for (auto& s : b.specs()) j["motion"][s.name] = b.get(s.name);
  j["motion"]["units"] = mp.units;
  j["motion"]["mapping"] = mp.mapping;
  return j;
}

}  // namespace

void save_motion_graph(const std::string& path, const MotionGraph& g) {
  Writer w;
  w.buf.append(kMagic, 8);
  w.put<uint32_t>(kGraphFileVersion);
  w.str(params_json(g).dump());
  w.put<uint32_t>(static_cast<uint32_t>(g.library.clips.size()));
  for (auto& c : g.library.clips) {
    std::error_code ec;
    auto abs = std::filesystem::absolute(c.path, ec);
    w.str(ec ? c.path : abs.string());
    w.put<uint64_t>(c.content_hash);
    w.put<uint64_t>(c.size());
  }
  w.put<uint64_t>(g.transitions.size());
  for (auto& t : g.transitions) {
    w.put(t.from);
    w.put(t.to);
    w.put(t.duration);
    w.put(t.similarity);
  }
  w.put<uint64_t>(fnv1a(w.buf.data(), w.buf.size()));
  write_file_atomic(path, w.buf);
}

GraphFileContents parse_motion_graph_file(const std::string& buf, const std::string& path) {
  if (buf.size() < 20 || std::memcmp(buf.data(), kMagic, 8) != 0)
    throw input_error(path + ": not a dancegraph motion-graph file (.dgraph)");
  uint64_t stored;
  std::memcpy(&stored, buf.data() + buf.size() - 8, 8);
  Reader r{buf, 8, path};
  const uint32_t version = r.get<uint32_t>();
  if (version != kGraphFileVersion)
    throw input_error(path + ": motion-graph file version " + std::to_string(version) + ", this dancegraph reads version " +
                      std::to_string(kGraphFileVersion) + "; rebuild it with dancegraph graph");
  if (fnv1a(buf.data(), buf.size() - 8) != stored) throw input_error(path + ": the motion-graph file is damaged (checksum mismatch)");
  GraphFileContents out;
  nlohmann::json pj;
  try {
    pj = nlohmann::json::parse(r.str());
    ParamTable a = bind_params("graph", out.params), b = bind_params("motion", out.motion_params);
    for (auto& [k, v] : pj.at("graph").items()) a.set(k, exact_number(v.get<double>()));
    for (auto& [k, v] : pj.at("motion").items())
      if (v.is_number()) b.set(k, exact_number(v.get<double>()));
    out.motion_params.units = pj["motion"].value("units", "");
    if (pj["motion"].contains("mapping")) out.motion_params.mapping = pj["motion"]["mapping"].get<std::map<std::string, std::string>>();
  } catch (const Error&) {
    throw input_error(path + ": damaged parameter block");
  } catch (const std::exception&) {
    throw input_error(path + ": damaged parameter block");
  }
  const uint32_t nclips = r.get<uint32_t>();
  if (nclips == 0 || nclips > buf.size()) throw input_error(path + ": damaged clip table");
  uint64_t frames = 0;
  for (uint32_t i = 0; i < nclips; ++i) {
    GraphFileContents::Clip c;
    c.path = r.str();
    c.hash = r.get<uint64_t>();
    c.frames = r.get<uint64_t>();
    if (c.frames < 2 || c.frames > (1ull << 31)) throw input_error(path + ": damaged clip table");
    frames += c.frames;
    out.clips.push_back(std::move(c));
  }
  if (frames > (1ull << 32)) throw input_error(path + ": damaged clip table");
  const uint64_t nt = r.get<uint64_t>();
  if (nt > buf.size() / kTransitionRecordBytes) throw input_error(path + ": damaged transition table");
  for (uint64_t i = 0; i < nt; ++i) {
    Transition t;
    t.from = r.get<uint32_t>();
    t.to = r.get<uint32_t>();
    t.duration = r.get<uint16_t>();
    t.similarity = r.get<float>();
    if (t.from >= frames || t.to >= frames || t.duration == 0) throw input_error(path + ": damaged transition table");
    out.transitions.push_back(t);
  }
  if (r.pos != buf.size() - 8) throw input_error(path + ": damaged motion-graph file (trailing bytes)");
  return out;
}

MotionGraph load_motion_graph(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw input_error(path + ": cannot open the motion-graph file");
  std::string buf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  GraphFileContents fc = parse_motion_graph_file(buf, path);
  MotionGraph g;
  g.params = fc.params;
  g.motion_params = fc.motion_params;
  for (auto& c : fc.clips) {
    std::error_code ec;
    if (!std::filesystem::exists(c.path, ec))
      throw input_error(path + ": source clip " + c.path + " is missing; rebuild the graph");
    if (hash_file(c.path) != c.hash)
      throw input_error(path + ": source clip " + c.path + " has changed since the graph was built; rebuild the graph");
    MotionClip clip = load_motion_clip(c.path, g.motion_params);
    if (clip.size() != c.frames) throw input_error(path + ": source clip " + c.path + " no longer gives the recorded frames");
    g.library.clips.push_back(std::move(clip));
  }
  g.library.index();
  require_keyframes(g.library, g.motion_params);
  g.transitions = std::move(fc.transitions);
  g.limits = transition_limits(g.library, g.params.omega_percentile);
  g.stats.frames = g.library.frames();
  prune_to_component(g);
  return g;
}

}  // namespace dg
