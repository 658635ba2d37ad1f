// The skeleton path of `posefair smooth`: load (BVH or glTF) -> choose joints and their
// options -> one Smooth call for all of them -> write the file -> world-space diagnostics.
#include "client/skeleton_command.h"

#include <sys/stat.h>

#include <fnmatch.h>

#include <algorithm>
#include <cstdio>
#include <fstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "client/bvh_file.h"
#include "client/bvh_skeleton.h"
#include "client/client.h"
#include "client/file_io.h"
#include "client/gltf_file.h"
#include "client/plot.h"
#include "client/skeleton.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"
#include "server/track_codec.h"

namespace posefair {
namespace {

// The file as tracks, whichever format it came in.
struct LoadedSkeleton {
  SkeletonFormat format = SkeletonFormat::kBvh;
  std::optional<BvhFile> bvh;
  std::optional<GltfFile> gltf;
  SkeletonAnimation animation;
  std::vector<int> group;  // per track: the animation it belongs to (BVH: all 0)
  std::vector<std::string> group_names;
};

std::optional<LoadedSkeleton> Load(const std::string& input, SkeletonFormat format) {
  LoadedSkeleton s;
  s.format = format;
  if (format == SkeletonFormat::kBvh) {
    absl::StatusOr<BvhFile> f = ReadBvhFile(input);
    if (!f.ok()) {
      Fail(absl::StrCat(input, ": ", f.status().message()));
      return std::nullopt;
    }
    s.animation = BvhAnimation(*f);
    s.bvh = *std::move(f);
    s.group.assign(s.animation.tracks.size(), 0);
    s.group_names = {Basename(input)};
    return s;
  }
  absl::StatusOr<GltfFile> f = GltfFile::Read(input);
  if (!f.ok()) {
    Fail(absl::StrCat(input, ": ", f.status().message()));
    return std::nullopt;
  }
  s.animation = f->animation();
  s.group = f->track_animation();
  s.group_names = f->animation_names();
  s.gltf = *std::move(f);
  return s;
}

bool Matches(const std::string& pattern, const JointTrack& t, const Rig& rig) {
  return fnmatch(pattern.c_str(), t.name.c_str(), 0) == 0 ||
         fnmatch(pattern.c_str(), rig.joints[t.joint].name.c_str(), 0) == 0;
}

bool MatchesAny(const std::optional<std::string>& patterns, const JointTrack& t, const Rig& rig) {
  if (!patterns) return false;
  for (absl::string_view p : absl::StrSplit(*patterns, ',', absl::SkipWhitespace())) {
    if (Matches(std::string(absl::StripAsciiWhitespace(p)), t, rig)) return true;
  }
  return false;
}

// One --joint 'PATTERN:key=value,...' override (the pattern may hold ':' itself, as Mixamo's
// "mixamorig:Hips"; the last ':' before the first '=' ends it).
struct JointOverride {
  std::string pattern;
  v1::SmoothingOptions options;
};

bool ReadOverride(const std::string& text, JointOverride& o) {
  const size_t eq = text.find('=');
  const size_t colon = text.rfind(':', eq);
  if (eq == std::string::npos || colon == std::string::npos || colon == 0) {
    Fail(absl::StrCat("--joint '", text, "': use PATTERN:key=value[,key=value...]"), 2);
    return false;
  }
  o.pattern = text.substr(0, colon);
  for (absl::string_view item : absl::StrSplit(text.substr(colon + 1), ',', absl::SkipWhitespace())) {
    const std::pair<std::string, std::string> kv = absl::StrSplit(item, absl::MaxSplits('=', 1));
    const std::string key(absl::StripAsciiWhitespace(kv.first));
    const std::string value(absl::StripAsciiWhitespace(kv.second));
    double v = 0;
    const bool number = absl::SimpleAtod(value, &v);
    if (key == "automatic" && (value.empty() || value == "true")) {
      o.options.set_automatic(true);
    } else if (key == "robust-loss" && (value == "none" || value == "huber" || value == "cauchy")) {
      o.options.set_robust_loss(value == "none"    ? v1::ROBUST_LOSS_NONE
                                : value == "huber" ? v1::ROBUST_LOSS_HUBER
                                                   : v1::ROBUST_LOSS_CAUCHY);
    } else if (number && key == "position-cutoff") {
      o.options.set_position_cutoff_hz(v);
    } else if (number && key == "orientation-cutoff") {
      o.options.set_orientation_cutoff_hz(v);
    } else if (number && key == "alpha") {
      o.options.set_alpha(v);
    } else if (number && key == "beta") {
      o.options.set_beta(v);
    } else {
      Fail(absl::StrCat("--joint '", text, "': '", item,
                        "' is not one of position-cutoff=HZ, orientation-cutoff=HZ, alpha=A, "
                        "beta=B, automatic, robust-loss=none|huber|cauchy"),
           2);
      return false;
    }
  }
  return true;
}

// The tracks to smooth (indices into the animation's), each as views over the animation's
// columns with its name, pins and options.
struct Selection {
  std::vector<size_t> index;
  std::vector<ColumnTrack> request;
};

std::optional<Selection> Select(const Args& a, const LoadedSkeleton& s) {
  std::vector<JointOverride> overrides;
  if (auto it = a.repeated.find("joint"); it != a.repeated.end()) {
    for (const std::string& text : it->second) {
      overrides.emplace_back();
      if (!ReadOverride(text, overrides.back())) return std::nullopt;
    }
  }
  std::vector<int64_t> pins;
  if (!ReadPins(a, pins)) return std::nullopt;
  const std::optional<std::string> only = Get(a, "joints"), exclude = Get(a, "exclude-joints");
  Selection sel;
  const Rig& rig = s.animation.rig;
  for (size_t i = 0; i < s.animation.tracks.size(); ++i) {
    const JointTrack& t = s.animation.tracks[i];
    if ((only && !MatchesAny(only, t, rig)) || MatchesAny(exclude, t, rig)) continue;
    ColumnTrack c;
    c.columns = TrackView{t.time, t.position, t.orientation, {}, {}};
    v1::Track& r = c.meta;
    r.set_name(t.name);
    r.mutable_pinned_frames()->Add(pins.begin(), pins.end());
    for (const JointOverride& o : overrides) {
      if (!Matches(o.pattern, t, rig)) continue;
      v1::Track merged;
      *merged.mutable_options() = o.options;
      *r.mutable_options() = EffectiveOptions(r.options(), merged);  // later overrides win
    }
    sel.index.push_back(i);
    sel.request.push_back(std::move(c));
  }
  if (sel.index.empty()) {
    Fail("no joint to smooth: --joints / --exclude-joints leave none of the file's animated joints");
    return std::nullopt;
  }
  return sel;
}

// Per frame (BVH) or key, whether --pin holds it: those keep their text / bytes. The pins
// are valid here (the smoothing accepted them).
std::vector<uint8_t> PinFlags(const ColumnTrack& t) {
  std::vector<uint8_t> flags;
  (void)PinnedFlags(t.meta, static_cast<int64_t>(t.columns.time.size()), flags);
  return flags;
}

int Write(const Args& a, const LoadedSkeleton& s, const Selection& sel,
          const std::vector<JointTrack>& smoothed) {
  const std::optional<std::string> o = Get(a, "o");
  if (s.format == SkeletonFormat::kGltf) {
    if (!o) return Fail("glTF output needs -o FILE (.gltf or .glb)", 2);
    std::vector<std::vector<uint8_t>> keep;
    for (const ColumnTrack& t : sel.request) keep.push_back(PinFlags(t));
    if (absl::Status st = s.gltf->Write(*o, smoothed, keep); !st.ok()) {
      return Fail(std::string(st.message()));
    }
    return 0;
  }
  const std::vector<uint8_t> keep = PinFlags(sel.request[0]);
  std::vector<uint8_t> replace;
  const std::vector<double> values = BvhValues(*s.bvh, smoothed, keep, replace);
  const std::vector<std::string> pieces = FormatBvhPieces(*s.bvh, values, replace, keep);
  if (!o) {
    for (const std::string& p : pieces) std::fwrite(p.data(), 1, p.size(), stdout);
    return 0;
  }
  const absl::Status written = WriteFileAtomically(*o, pieces);
  return written.ok() ? 0 : Fail(std::string(written.message()));
}

// World displacements per animation group: the summary table's rows and the report's.
struct GroupDisplacement {
  std::string name;
  std::vector<JointDisplacement> joints;
  size_t largest = 0;
};

std::vector<GroupDisplacement> Displacements(const LoadedSkeleton& s, const Selection& sel,
                                             const std::vector<JointTrack>& smoothed) {
  std::vector<GroupDisplacement> out;
  for (size_t g = 0; g < s.group_names.size(); ++g) {
    TrackSet before, after;
    for (size_t i = 0; i < sel.index.size(); ++i) {
      if (s.group[sel.index[i]] != static_cast<int>(g)) continue;
      before.push_back(&s.animation.tracks[sel.index[i]]);
      after.push_back(&smoothed[i]);
    }
    if (before.empty()) continue;
    GroupDisplacement d;
    d.name = s.group_names[g];
    d.joints = WorldDisplacements(s.animation.rig, before, after);
    for (size_t j = 0; j < d.joints.size(); ++j) {
      if (d.joints[j].rms > d.joints[d.largest].rms) d.largest = j;
    }
    out.push_back(std::move(d));
  }
  return out;
}

void PrintJointLine(const v1::TrackDiagnostics& d) {
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  std::string line = absl::StrFormat("  %-24s", d.name());
  if (d.has_position()) {
    absl::StrAppendFormat(&line, " position %6.2f Hz rms %.4g", d.position().cutoff_hz(),
                          d.position().rms_correction());
  }
  if (d.has_orientation()) {
    absl::StrAppendFormat(&line, " orientation %6.2f Hz rms %.3f deg, %d it",
                          d.orientation().cutoff_hz(), d.orientation().rms_correction() * kDeg,
                          d.orientation().iterations());
  }
  for (const v1::CurveDiagnostics* c : {&d.position(), &d.orientation()}) {
    if (c->termination() != v1::TERMINATION_CONVERGENCE &&
        c->termination() != v1::TERMINATION_UNSPECIFIED) {
      absl::StrAppend(&line, " ", Termination(*c));
    }
  }
  Say(line);
}

void PrintSkeletonSummary(const std::vector<v1::TrackDiagnostics>& diagnostics,
                          const std::vector<GroupDisplacement>& groups,
                          double seconds) {
  double solve = 0;
  for (const v1::TrackDiagnostics& d : diagnostics) solve += d.solve_seconds();
  Say("%d joints smoothed in one request, %.1f ms of solves (%.1f ms wall)", diagnostics.size(),
      solve * 1e3, seconds * 1e3);
  // How the weights were chosen, as the first joint with each curve says.
  std::string weights;
  for (const bool position : {true, false}) {
    for (const v1::TrackDiagnostics& d : diagnostics) {
      if (!(position ? d.has_position() : d.has_orientation())) continue;
      absl::StrAppend(&weights, weights.empty() ? "" : "; ", position ? "position " : "orientation ",
                      WeightSource(position ? d.position() : d.orientation()));
      break;
    }
  }
  if (!weights.empty()) Say("  weights: %s", weights);
  for (const v1::TrackDiagnostics& d : diagnostics) PrintJointLine(d);
  for (const GroupDisplacement& g : groups) {
    Say("world displacement of the joints (%s, file units): rms / max", g.name);
    for (const JointDisplacement& j : g.joints) {
      Say("  %-24s %.4g / %.4g at %.3f s", j.name, j.rms, j.max, j.max_time);
    }
    const JointDisplacement& big = g.joints[g.largest];
    Say("largest: %s, rms %.4g, max %.4g at %.3f s", big.name, big.rms, big.max, big.max_time);
  }
}

int WriteReport(const std::string& path, const std::vector<v1::TrackDiagnostics>& r,
                const std::vector<GroupDisplacement>& groups) {
  v1::SmoothResponse diagnostics;
  diagnostics.mutable_diagnostics()->Add(r.begin(), r.end());
  std::string json;
  google::protobuf::Struct report;
  if (!google::protobuf::util::MessageToJsonString(diagnostics, &json).ok() ||
      !google::protobuf::util::JsonStringToMessage(json, &report).ok()) {
    return Fail("cannot encode the report");
  }
  google::protobuf::ListValue* list =
      (*report.mutable_fields())["skeleton"].mutable_list_value();
  for (const GroupDisplacement& g : groups) {
    google::protobuf::Struct& group = *list->add_values()->mutable_struct_value();
    auto& f = *group.mutable_fields();
    f["animation"].set_string_value(g.name);
    f["largest"].set_string_value(g.joints[g.largest].name);
    google::protobuf::ListValue* joints = f["joints"].mutable_list_value();
    for (const JointDisplacement& j : g.joints) {
      auto& jf = *joints->add_values()->mutable_struct_value()->mutable_fields();
      jf["name"].set_string_value(j.name);
      jf["rms_world_displacement"].set_number_value(j.rms);
      jf["max_world_displacement"].set_number_value(j.max);
      jf["max_time"].set_number_value(j.max_time);
    }
  }
  return WriteJson(path, report);
}

// --plot: world positions of the --plot-joints (default the most displaced) before and
// after, one file per joint (the second and later as FILE-JOINT.EXT).
int Plot(const std::string& plot, const Args& a, const LoadedSkeleton& s, const Selection& sel,
         const std::vector<JointTrack>& smoothed, const std::vector<GroupDisplacement>& groups) {
  std::vector<std::string> names;
  if (const auto j = Get(a, "plot-joints")) {
    names = absl::StrSplit(*j, ',', absl::SkipWhitespace());
  } else {
    names.push_back(groups[0].joints[groups[0].largest].name);
  }
  const Rig& rig = s.animation.rig;
  TrackSet before, after;
  for (size_t i = 0; i < sel.index.size(); ++i) {
    if (s.group[sel.index[i]] != s.group[sel.index[0]]) continue;
    before.push_back(&s.animation.tracks[sel.index[i]]);
    after.push_back(&smoothed[i]);
  }
  const std::vector<double>& times = before[0]->time;
  for (size_t n = 0; n < names.size(); ++n) {
    int joint = -1;
    for (size_t j = 0; j < rig.joints.size(); ++j) joint = rig.joints[j].name == names[n] ? j : joint;
    if (joint < 0) return Fail(absl::StrCat("--plot-joints: no joint \"", names[n], "\""), 2);
    std::vector<double> in(3 * times.size()), out(3 * times.size());
    for (size_t k = 0; k < times.size(); ++k) {
      std::copy_n(&WorldPositions(rig, before, times[k])[3 * joint], 3, &in[3 * k]);
      std::copy_n(&WorldPositions(rig, after, times[k])[3 * joint], 3, &out[3 * k]);
    }
    PlotInput p;
    p.title = absl::StrCat(names[n], " (world position, file units)");
    p.time = times;
    p.position_in = in;
    p.position_out = out;
    p.metres = false;
    std::string file = plot;
    if (n > 0) file.insert(file.size() - 4, absl::StrCat("-", names[n]));
    if (absl::Status st = WritePlot(file, p); !st.ok()) return Fail(std::string(st.message()));
    Say("plot written to %s", file);
  }
  return 0;
}

}  // namespace

std::optional<SkeletonFormat> SkeletonFormatOf(const std::string& path,
                                               const std::optional<std::string>& format) {
  if (format) {
    if (*format == "bvh") return SkeletonFormat::kBvh;
    if (*format == "gltf") return SkeletonFormat::kGltf;
    return std::nullopt;
  }
  const std::string lower = absl::AsciiStrToLower(path);
  if (absl::EndsWith(lower, ".bvh")) return SkeletonFormat::kBvh;
  if (absl::EndsWith(lower, ".gltf") || absl::EndsWith(lower, ".glb")) return SkeletonFormat::kGltf;
  // Only a regular file is sniffed: reading a pipe's first bytes would take them from the read.
  struct stat info {};
  if (stat(path.c_str(), &info) != 0 || !S_ISREG(info.st_mode)) return std::nullopt;
  char bytes[12] = {};
  std::ifstream(path, std::ios::binary).read(bytes, sizeof(bytes));
  absl::string_view head(bytes, sizeof(bytes));
  if (absl::StartsWith(head, "glTF")) return SkeletonFormat::kGltf;
  head.remove_prefix(ByteOrderMarkSize(head));
  if (absl::StartsWith(head, "HIERARCHY")) return SkeletonFormat::kBvh;
  return std::nullopt;
}

int SmoothSkeleton(const Args& a, const std::string& input, SkeletonFormat format,
                   const Connection& connection, const v1::SmoothingOptions& options,
                   absl::Duration timeout, int64_t* frames) {
  const auto start = absl::Now();
  Phase("reading");
  std::optional<LoadedSkeleton> s = Load(input, format);
  if (!s) return 1;
  std::optional<Selection> sel = Select(a, *s);
  if (!sel) return 2;
  for (const ColumnTrack& t : sel->request) {
    *frames = std::max<int64_t>(*frames, static_cast<int64_t>(t.columns.time.size()));
  }
  const std::optional<std::string> report = Get(a, "report");
  Phase("solving");
  std::vector<SmoothedColumns> out;
  const absl::StatusOr<std::vector<v1::TrackDiagnostics>> r =
      SmoothColumns(connection, sel->request, options, timeout, out);
  if (!r.ok()) {
    if (report) WriteFailureReport(*report, r.status());
    return Fail(absl::StrCat(input, ": ", absl::StatusCodeToString(r.status().code()), ": ",
                             r.status().message()));
  }
  std::vector<JointTrack> smoothed;
  for (size_t i = 0; i < sel->index.size(); ++i) {
    const JointTrack& in = s->animation.tracks[sel->index[i]];
    JointTrack t;
    t.name = in.name;
    t.joint = in.joint;
    t.time = in.time;
    t.position = std::move(out[i].position);
    t.orientation = std::move(out[i].orientation);
    smoothed.push_back(std::move(t));
  }
  Phase("writing");
  if (int c = Write(a, *s, *sel, smoothed); c != 0) return c;
  const std::vector<GroupDisplacement> groups = Displacements(*s, *sel, smoothed);
  PrintSkeletonSummary(*r, groups, absl::ToDoubleSeconds(absl::Now() - start));
  if (const auto plot = Get(a, "plot")) {
    if (int c = Plot(*plot, a, *s, *sel, smoothed, groups); c != 0) return c;
  }
  return report ? WriteReport(*report, *r, groups) : 0;
}

}  // namespace posefair
