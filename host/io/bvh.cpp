#include "host/io/bvh.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <sstream>

#include "host/util/interrupt.h"
#include "host/util/error.h"
#include "host/util/atomic_file.h"

namespace dg {

int BvhClip::find(const std::string& joint_name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == joint_name) return static_cast<int>(i);
  return -1;
}

namespace {

// Reads whitespace-separated tokens, one line at a time, tracking the line number.
class Lexer {
 public:
  Lexer(std::istream& in, std::string name) : in_(in), name_(std::move(name)) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw input_error(name_ + ":" + std::to_string(line_no_) + ": " + what);
  }
  // Next token, or "" at end of file.
  std::string next() {
    while (pos_ >= tokens_.size()) {
      if (!read_line()) return {};
    }
    return tokens_[pos_++];
  }
  std::string expect(const char* what) {
    std::string t = next();
    if (t.empty()) fail(std::string("unexpected end of file, expected ") + what);
    return t;
  }
  double number(const char* what) {
    std::string t = expect(what);
    return parse_number(t, what);
  }
  double parse_number(const std::string& t, const char* what) const {
    double v = 0;
    const char* b = t.data();
    const char* e = b + t.size();
    if (*b == '+') ++b;
    auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e) {
      // from_chars rejects ".5" on some libraries; strtod accepts it.
      char* end = nullptr;
      errno = 0;
      v = std::strtod(t.c_str(), &end);
      if (end != t.c_str() + t.size() || t.empty()) fail(std::string("'") + printable(t) + "' is not a number (" + what + ")");
    }
    if (!std::isfinite(v)) fail(std::string("non-finite value '") + printable(t) + "' (" + what + ")");
    return v;
  }
  int64_t line() const { return line_no_; }
  // The rest of the current line as tokens (for MOTION frames), and move to the next line.
  bool next_line_tokens(std::vector<std::string>& out) {
    if (pos_ < tokens_.size()) {
      out.assign(tokens_.begin() + pos_, tokens_.end());
      pos_ = tokens_.size();
      return true;
    }
    while (read_line()) {
      if (tokens_.empty()) continue;
      out = tokens_;
      pos_ = tokens_.size();
      return true;
    }
    return false;
  }
  static std::string printable(const std::string& s) {
    std::string o;
    for (unsigned char c : s.substr(0, 40)) o += (c >= 32 && c < 127) ? static_cast<char>(c) : '?';
    return o;
  }

 private:
  bool read_line() {
    if (!std::getline(in_, buf_)) return false;
    ++line_no_;
    tokens_.clear();
    pos_ = 0;
    size_t i = 0;
    for (char& c : buf_)
      if (c == '\0') fail("binary data (a NUL byte): not a BVH text file");
    while (i < buf_.size()) {
      while (i < buf_.size() && std::isspace(static_cast<unsigned char>(buf_[i]))) ++i;
      size_t j = i;
      while (j < buf_.size() && !std::isspace(static_cast<unsigned char>(buf_[j]))) ++j;
      if (j > i) tokens_.push_back(buf_.substr(i, j - i));
      i = j;
    }
    return true;
  }
  std::istream& in_;
  std::string name_, buf_;
  std::vector<std::string> tokens_;
  size_t pos_ = 0;
  int64_t line_no_ = 0;
};

BvhChannel parse_channel(Lexer& lx, const std::string& t) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i)
    if (strcasecmp(t.c_str(), names[i]) == 0) return static_cast<BvhChannel>(i);
  lx.fail("unknown channel '" + Lexer::printable(t) + "'");
}

void parse_joint(Lexer& lx, BvhClip& clip, int parent, const std::string& name, int depth) {
  if (depth > 256) lx.fail("hierarchy nested deeper than 256 joints");
  BvhJoint j;
  j.name = name;
  j.parent = parent;
  const int index = static_cast<int>(clip.joints.size());
  if (lx.expect("'{'") != "{") lx.fail("expected '{' after joint " + name);
  bool have_offset = false, have_channels = false;
  clip.joints.push_back(j);
  while (true) {
    std::string t = lx.expect("'}'");
    if (t == "}") break;
    if (t == "OFFSET") {
      glm::dvec3 o;
      for (int a = 0; a < 3; ++a) o[a] = lx.number("OFFSET");
      clip.joints[index].offset = o;
      have_offset = true;
    } else if (t == "CHANNELS") {
      const double n = lx.number("channel count");
      if (n != 3 && n != 6 && n != 0 && !(n > 0 && n <= 6 && n == std::floor(n)))
        lx.fail("joint " + name + " has " + std::to_string(n) + " channels (expected 3 or 6)");
      clip.joints[index].first_channel = clip.channels;
      for (int c = 0; c < static_cast<int>(n); ++c) clip.joints[index].channels.push_back(parse_channel(lx, lx.expect("a channel name")));
      clip.channels += static_cast<int>(n);
      have_channels = true;
    } else if (t == "JOINT") {
      if (!have_channels) lx.fail("joint " + name + " has no CHANNELS line");
      parse_joint(lx, clip, index, lx.expect("joint name"), depth + 1);
    } else if (t == "End" || t == "END") {
      lx.expect("Site");
      if (lx.expect("'{'") != "{") lx.fail("expected '{' after End Site");
      if (lx.expect("OFFSET") != "OFFSET") lx.fail("expected OFFSET in End Site");
      glm::dvec3 o;
      for (int a = 0; a < 3; ++a) o[a] = lx.number("End Site OFFSET");
      if (lx.expect("'}'") != "}") lx.fail("expected '}' closing End Site");
      clip.joints[index].has_end_site = true;
      clip.joints[index].end_offset = o;
    } else if (t == "MOTION" || t == "ROOT") {
      lx.fail("unbalanced braces: '" + t + "' inside joint " + name);
    } else {
      lx.fail("unexpected '" + Lexer::printable(t) + "' in joint " + name);
    }
  }
  if (!have_offset) lx.fail("joint " + name + " has no OFFSET");
  if (!have_channels) lx.fail("joint " + name + " has no CHANNELS line");
}

BvhClip parse_stream(std::istream& in, const std::string& name) {
  Lexer lx(in, name);
  BvhClip clip;
  clip.path = name;
  std::string t = lx.next();
  if (t.empty()) throw input_error(name + ": empty file (not a BVH)");
  if (t != "HIERARCHY") lx.fail("not a BVH file: expected HIERARCHY, found '" + Lexer::printable(t) + "'");
  t = lx.expect("ROOT");
  if (t != "ROOT") lx.fail("expected ROOT, found '" + Lexer::printable(t) + "'");
  parse_joint(lx, clip, -1, lx.expect("root name"), 0);
  t = lx.expect("MOTION");
  if (t == "ROOT") lx.fail("several ROOT skeletons in one file are not supported");
  if (t != "MOTION") lx.fail("expected MOTION after the hierarchy, found '" + Lexer::printable(t) + "' (unbalanced braces?)");
  if (clip.channels == 0) lx.fail("the skeleton has no channels");
  if (lx.expect("Frames:") != "Frames:") lx.fail("expected 'Frames:'");
  const double declared = lx.number("frame count");
  if (declared < 0 || declared != std::floor(declared) || declared > 1e9) lx.fail("bad frame count");
  std::string ft = lx.expect("Frame Time:");
  if (ft == "Frame") {
    if (lx.expect("Time:") != "Time:") lx.fail("expected 'Frame Time:'");
  } else if (ft != "FrameTime:") {
    lx.fail("expected 'Frame Time:'");
  }
  clip.frame_time = lx.number("frame time");
  if (!(clip.frame_time > 0) || clip.frame_time > 10) lx.fail("frame time must be positive and at most 10 s");
  clip.motion.reserve(static_cast<size_t>(std::min(declared, 2e6)) * clip.channels);
  std::vector<std::string> tok;
  while (lx.next_line_tokens(tok)) {
    if (static_cast<int>(tok.size()) != clip.channels)
      lx.fail("frame " + std::to_string(clip.frames + 1) + " has " + std::to_string(tok.size()) + " values, expected " +
              std::to_string(clip.channels));
    for (auto& s : tok) clip.motion.push_back(lx.parse_number(s, "motion value"));
    if (++clip.frames % 512 == 0) throw_if_interrupted();  // a long clip takes seconds
  }
  const int64_t d = static_cast<int64_t>(declared);
  if (clip.frames == 0) throw input_error(name + ": no motion frames");
  if (clip.frames != d) {
    if (std::llabs(clip.frames - d) <= 1)
      clip.warnings.push_back(name + ": header declares " + std::to_string(d) + " frames, the data has " +
                              std::to_string(clip.frames) + "; using the data");
    else if (clip.frames < d)
      throw input_error(name + ":" + std::to_string(lx.line()) + ": truncated motion section: " + std::to_string(d) +
                        " frames declared, " + std::to_string(clip.frames) + " found");
    else
      throw input_error(name + ": " + std::to_string(clip.frames) + " frames of data but " + std::to_string(d) +
                        " declared");
  }
  return clip;
}

}  // namespace

BvhClip read_bvh(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw input_error(path + ": is a directory, not a BVH file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw input_error(path + ": cannot open (" + std::strerror(errno) + ")");
  std::vector<char> buffer(1 << 20);
  in.rdbuf()->pubsetbuf(buffer.data(), buffer.size());
  return parse_stream(in, path);
}

BvhClip parse_bvh(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  return parse_stream(in, name);
}

static const char* channel_name(BvhChannel c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  return names[static_cast<int>(c)];
}

namespace {

// A value as BVH writes it: six decimals, or for a magnitude too large for fixed notation to fit
// a line (1e308 would take 300 digits), %.17g, which every BVH reader parses.
std::string bvh_number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, std::abs(v) < 1e15 ? "%.6f" : "%.17g", v);
  return buf;
}

// Everything before the first frame: the hierarchy and the MOTION header.
std::string format_bvh_header(const BvhClip& clip) {
  std::string out = "HIERARCHY\n";
  char buf[256];
  // Children lists, to write the tree in order.
  std::vector<std::vector<int>> children(clip.joints.size());
  for (size_t i = 1; i < clip.joints.size(); ++i) children[clip.joints[i].parent].push_back(static_cast<int>(i));
  auto write = [&](auto&& self, int j, int depth) -> void {
    const std::string ind(depth, '\t');
    const BvhJoint& jt = clip.joints[j];
    out += ind + (depth == 0 ? "ROOT " : "JOINT ") + jt.name + "\n" + ind + "{\n";
    out += ind + "\tOFFSET " + bvh_number(jt.offset.x) + " " + bvh_number(jt.offset.y) + " " + bvh_number(jt.offset.z) + "\n";
    out += ind + "\tCHANNELS " + std::to_string(jt.channels.size());
    for (auto c : jt.channels) out += std::string(" ") + channel_name(c);
    out += "\n";
    for (int c : children[j]) self(self, c, depth + 1);
    if (jt.has_end_site) {
      out += ind + "\tEnd Site\n" + ind + "\t{\n" + ind + "\t\tOFFSET " + bvh_number(jt.end_offset.x) + " " +
             bvh_number(jt.end_offset.y) + " " + bvh_number(jt.end_offset.z) + "\n" + ind + "\t}\n";
    }
    out += ind + "}\n";
  };
  write(write, 0, 0);
  std::snprintf(buf, sizeof buf, "MOTION\nFrames: %lld\nFrame Time: %.8f\n", static_cast<long long>(clip.frames), clip.frame_time);
  out += buf;
  return out;
}

void append_frame(std::string& out, const double* values, int channels) {
  for (int c = 0; c < channels; ++c) {
    if (c) out += ' ';
    out += bvh_number(values[c]);
  }
  out += "\n";
}

}  // namespace

std::string format_bvh(const BvhClip& clip) {
  std::string out = format_bvh_header(clip);
  for (int64_t f = 0; f < clip.frames; ++f) append_frame(out, clip.motion.data() + f * clip.channels, clip.channels);
  return out;
}

// Frame by frame into the file: a long dance's text is never held whole.
void write_bvh(const std::string& path, const BvhClip& clip) {
  write_bvh(path, clip, [&clip](int64_t f, double* values) {
    std::copy_n(clip.motion.data() + f * clip.channels, clip.channels, values);
  });
}

void write_bvh(const std::string& path, const BvhClip& clip, const BvhFrameFn& frame) {
  AtomicFile file(path);
  auto put = [&](const std::string& text) {
    if (std::fwrite(text.data(), 1, text.size(), file.stream()) != text.size()) throw output_error(path + ": write failed (disk full?)");
  };
  put(format_bvh_header(clip));
  std::string line;
  std::vector<double> values(static_cast<size_t>(clip.channels));
  for (int64_t f = 0; f < clip.frames; ++f) {
    frame(f, values.data());
    line.clear();
    append_frame(line, values.data(), clip.channels);
    put(line);
  }
  file.commit();
}

int add_baked_joint(BvhClip& clip, const std::string& name, int parent, const glm::dvec3& offset) {
  BvhJoint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  if (parent < 0) j.channels = {BvhChannel::Xposition, BvhChannel::Yposition, BvhChannel::Zposition};
  for (BvhChannel c : {BvhChannel::Zrotation, BvhChannel::Xrotation, BvhChannel::Yrotation}) j.channels.push_back(c);
  j.first_channel = clip.channels;
  clip.channels += static_cast<int>(j.channels.size());
  clip.joints.push_back(j);
  return static_cast<int>(clip.joints.size() - 1);
}

glm::dmat3 channel_rotation(const BvhJoint& j, const double* values) {
  glm::dmat4 r(1.0);
  for (size_t c = 0; c < j.channels.size(); ++c) {
    const double a = glm::radians(values[c]);
    switch (j.channels[c]) {
      case BvhChannel::Xrotation: r = glm::rotate(r, a, glm::dvec3(1, 0, 0)); break;
      case BvhChannel::Yrotation: r = glm::rotate(r, a, glm::dvec3(0, 1, 0)); break;
      case BvhChannel::Zrotation: r = glm::rotate(r, a, glm::dvec3(0, 0, 1)); break;
      default: break;
    }
  }
  return glm::dmat3(r);
}

void forward_kinematics(const BvhClip& clip, int64_t frame, std::vector<glm::dmat4>& world, bool rest) {
  world.resize(clip.joints.size());
  const double* values = rest ? nullptr : clip.motion.data() + frame * clip.channels;
  for (size_t i = 0; i < clip.joints.size(); ++i) {
    const BvhJoint& j = clip.joints[i];
    glm::dvec3 t = j.offset;
    glm::dmat3 r(1.0);
    if (values) {
      const double* v = values + j.first_channel;
      for (size_t c = 0; c < j.channels.size(); ++c) {
        if (j.channels[c] == BvhChannel::Xposition) t.x = v[c];
        if (j.channels[c] == BvhChannel::Yposition) t.y = v[c];
        if (j.channels[c] == BvhChannel::Zposition) t.z = v[c];
      }
      r = channel_rotation(j, v);
    }
    glm::dmat4 local(r);
    local[3] = glm::dvec4(t, 1.0);
    world[i] = j.parent < 0 ? local : world[j.parent] * local;
  }
}

}  // namespace dg
