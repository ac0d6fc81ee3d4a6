#include "bench/planar_report.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "bench/json_writer.h"
#include "bench/sift_pipeline.h"
#include "bench/synthetic_scenes.h"

namespace bench {
namespace {

constexpr const char* kPeer = "sift";
constexpr const char* kOurs = "ours";

std::string Percent(double v) {
  return std::isfinite(v) ? absl::StrFormat("%5.1f%%", 100 * v) : "    -";
}
std::string Fixed(double v, int width, int decimals) {
  return std::isfinite(v) ? absl::StrFormat("%*.*f", width, decimals, v)
                          : absl::StrFormat("%*s", width, "-");
}

double Quotient(double a, double b) { return b > 0 ? a / b : NAN; }

void WriteTally(JsonWriter& json, const Tally& t) {
  json.BeginObject()
      .NumberField("recognition_rate", t.recognition_rate())
      .NumberField("false_positive_rate", t.false_positive_rate())
      .NumberField("mean_corner_error_px", t.mean_corner_error_px())
      .NumberField("ms_per_image", t.ms_per_image())
      .NumberField("cpu_ms_per_image", t.cpu_ms_per_image())
      .NumberField("plausible_false_positive_rate", t.plausible_false_positive_rate())
      .NumberField("scene_false_positive_rate", t.scene_false_positive_rate())
      .IntField("scenes", t.scenes)
      .IntField("objects", t.objects)
      .IntField("recognised", t.recognised)
      .IntField("wrong_pose", t.wrong_pose)
      .IntField("false_positives", t.false_positives)
      .IntField("plausible_false_positives", t.plausible_false_positives)
      .IntField("absent_decisions", t.absent_decisions)
      .IntField("extra_instances", t.extra_instances)
      .NumberField("score_ece", t.calibration.expected_calibration_error())
      .NumberField("doubled_octave_inlier_share", t.doubled_octave_inlier_share())
      .BeginObject("stage_ms_per_image")
      .NumberField("features", Quotient(t.stage_sum.features_ms, t.scenes))
      .NumberField("match", Quotient(t.stage_sum.match_ms, t.scenes))
      .NumberField("verify", Quotient(t.stage_sum.verify_ms, t.scenes))
      .EndObject();
  json.BeginObject("misses_by_model");
  for (const auto& [name, n] : t.misses_by_model) json.IntField(name, n);
  json.EndObject().BeginObject("false_positives_by_model");
  for (const auto& [name, n] : t.false_positives_by_model) json.IntField(name, n);
  json.EndObject().EndObject();
}

void WritePeer(JsonWriter& json, const SiftPeerOptions& o) {
  json.BeginObject()
      .StringField("pipeline", o.name)
      .BoolField("inverted_search", o.inverted_search)
      .NumberField("ratio", o.ratio)
      .StringField("ratio_test", o.ratio_test == RatioTest::kSquaredAtMost
                                     ? "squared_distances_at_most"
                                     : "distances_below")
      .NumberField("ransac_threshold_px", o.ransac_threshold_px)
      .IntField("min_inliers", o.min_inliers)
      .IntField("kd_trees", o.kd_trees)
      .IntField("checks", o.checks)
      .EndObject();
}

// A pipeline's tally over every suite but the catalogue-scaling ones: empty when only those ran.
const Tally& Overall(const PlanarBenchResult& r, const std::string& pipeline) {
  static const Tally kNone;
  const auto it = r.overall.find(pipeline);
  return it == r.overall.end() ? kNone : it->second;
}

}  // namespace

void PrintPlanarTable(const PlanarBenchResult& r, std::ostream& out) {
  out << "Planar recognition: rate = recognised / shown objects,\n"
         "fp = false positives / absent-object decisions,\n"
         "err = mean corner error (px) over recognised objects,\n"
         "ms = wall clock per image, one thread.\n\n";
  // Each pipeline's block is as wide as its name needs, so rows line up under the header.
  auto name_width = [](const std::string& p) { return std::max<int>(6, p.size()); };
  std::string header = absl::StrFormat("%-20s %-13s %4s %4s", "condition", "suite", "imgs", "objs");
  for (const std::string& p : r.pipelines) {
    header +=
        absl::StrFormat(" | %-*s %6s %7s %6s %7s", name_width(p), p, "rate", "fp", "err", "ms");
  }
  out << header << "\n" << std::string(header.size(), '-') << "\n";
  for (const ConditionResult& c : r.conditions) {
    if (c.catalogue_scaling) continue;
    const Tally& any = c.by_pipeline.begin()->second;
    std::string line =
        absl::StrFormat("%-20s %-13s %4d %4d", c.name, c.suite, any.scenes, any.objects);
    for (const std::string& p : r.pipelines) {
      const Tally& t = c.by_pipeline.at(p);
      line += absl::StrFormat(" | %-*s %6s %7s %6s %7s", name_width(p), "",
                              Percent(t.recognition_rate()),
                              absl::StrFormat("%d/%d", t.false_positives, t.absent_decisions),
                              Fixed(t.mean_corner_error_px(), 6, 2), Fixed(t.ms_per_image(), 7, 1));
    }
    out << line << "\n";
  }

  out << "\nOverall (" << r.overall.begin()->second.scenes << " images)\n";
  out << absl::StrFormat("%-28s", "");
  for (const std::string& p : r.pipelines) out << absl::StrFormat("%15s", p);
  out << "\n";
  auto row = [&](const char* label, auto value) {
    out << absl::StrFormat("%-28s", label);
    for (const std::string& p : r.pipelines) out << absl::StrFormat("%15s", value(Overall(r, p)));
    out << "\n";
  };
  row("recognition rate", [](const Tally& t) { return Percent(t.recognition_rate()); });
  row("false-positive rate",
      [](const Tally& t) { return absl::StrFormat("%.2f%%", 100 * t.false_positive_rate()); });
  row("  with a plausible outline", [](const Tally& t) {
    return absl::StrFormat("%.2f%%", 100 * t.plausible_false_positive_rate());
  });
  row("scenes with a false positive",
      [](const Tally& t) { return Percent(t.scene_false_positive_rate()); });
  row("wrong pose (present, > thr)",
      [](const Tally& t) { return absl::StrFormat("%d", t.wrong_pose); });
  row("mean corner error px", [](const Tally& t) { return Fixed(t.mean_corner_error_px(), 1, 2); });
  const Tally& peer = Overall(r, kPeer);
  // Over the objects both this pipeline and the peer found, this one's error / the peer's.
  row("  where sift found it too", [&](const Tally& t) {
    if (&t == &peer) return std::string("-");
    const CommonCornerError common = CornerErrorOverCommonObjects(t, peer);
    return absl::StrCat(Fixed(common.error_px, 1, 2), " / ", Fixed(common.other_error_px, 1, 2));
  });
  row("ms per image", [](const Tally& t) { return Fixed(t.ms_per_image(), 1, 1); });
  row("CPU ms per image", [](const Tally& t) { return Fixed(t.cpu_ms_per_image(), 1, 1); });
  row("  features ms",
      [](const Tally& t) { return Fixed(Quotient(t.stage_sum.features_ms, t.scenes), 1, 1); });
  row("  match ms",
      [](const Tally& t) { return Fixed(Quotient(t.stage_sum.match_ms, t.scenes), 1, 1); });
  row("  verify ms",
      [](const Tally& t) { return Fixed(Quotient(t.stage_sum.verify_ms, t.scenes), 1, 1); });
  for (const std::string& p : r.pipelines) {
    if (p == kPeer) continue;
    const Tally& t = Overall(r, p);
    out << absl::StrFormat("%s / %s: recognition rate x%.2f, ms per image x%.2f (CPU x%.2f)\n", p,
                           kPeer, Quotient(t.recognition_rate(), peer.recognition_rate()),
                           Quotient(t.ms_per_image(), peer.ms_per_image()),
                           Quotient(t.cpu_ms_per_image(), peer.cpu_ms_per_image()));
  }

  out << "\nSplits (recognition rate; defaults are chosen on the tuning objects only)\n";
  // One row per split: `label` after the split's name, `value` of each pipeline's tally.
  const auto split_rows = [&](std::string_view label, auto value) {
    for (std::string_view split : {kTuningSplit, kTestSplit}) {
      out << absl::StrFormat("%-28s", std::string(split) + std::string(label));
      for (const std::string& p : r.pipelines) {
        out << absl::StrFormat("%15s", value(Overall(r, p), split));
      }
      out << "\n";
    }
  };
  split_rows("", [](const Tally& t, std::string_view split) {
    return Percent(t.recognition_rate(split));
  });
  split_rows(" corner error px", [](const Tally& t, std::string_view split) {
    return Fixed(t.mean_corner_error_px(split), 1, 3);
  });

  const ScoreCalibration& calibration = Overall(r, kOurs).calibration;
  out << absl::StrFormat(
      "\nScore calibration (%s; every hypothesis with a homography): ECE %.3f\n", kOurs,
      calibration.expected_calibration_error());
  out << absl::StrFormat("%-12s %8s %10s %11s\n", "score", "n", "precision", "mean score");
  for (int b = 0; b < ScoreCalibration::kBins; ++b) {
    out << absl::StrFormat("[%.1f, %.1f%c %8d %10s %11s\n", 0.1 * b, 0.1 * (b + 1),
                           b + 1 == ScoreCalibration::kBins ? ']' : ')', calibration.count[b],
                           Percent(calibration.precision(b)),
                           Fixed(Quotient(calibration.score_sum[b], calibration.count[b]), 1, 3));
  }

  bool scaling_header = false;
  for (const ConditionResult& c : r.conditions) {
    if (!c.catalogue_scaling) continue;
    if (!scaling_header) {
      out << "\nCatalogue scaling (the same scenes; catalogue grown with distractors)\n";
      scaling_header = true;
    }
    out << absl::StrFormat("%5d objects", c.catalogue_size);
    for (const auto& [p, t] : c.by_pipeline) {
      out << absl::StrFormat("  %s %s fp %d/%d %.1f ms", p, Percent(t.recognition_rate()),
                             t.false_positives, t.absent_decisions, t.ms_per_image());
    }
    out << "\n";
  }
  for (const std::string& note : r.notes) out << "note: " << note << "\n";
}

std::string PlanarJson(const PlanarBenchResult& r, const RunInfo& info) {
  JsonWriter json;
  json.BeginObject().StringField("suite", "planar");

  json.BeginObject("pipelines");
  for (const std::string& p : r.pipelines) WriteTally(json.Key(p), Overall(r, p));
  json.EndObject();

  json.BeginObject("conditions");
  for (const ConditionResult& c : r.conditions) {
    if (c.catalogue_scaling) continue;
    json.BeginObject(c.name);
    for (const std::string& p : r.pipelines)
      json.NumberField(p, c.by_pipeline.at(p).recognition_rate());
    json.EndObject();
  }
  json.EndObject();

  const Tally& peer = Overall(r, kPeer);
  json.BeginObject("ratios");
  for (const std::string& p : r.pipelines) {
    if (p == kPeer) continue;
    const Tally& t = Overall(r, p);
    json.BeginObject(p + "_vs_" + kPeer)
        .NumberField("recognition_rate", Quotient(t.recognition_rate(), peer.recognition_rate()))
        .NumberField("ms_per_image", Quotient(t.ms_per_image(), peer.ms_per_image()))
        .NumberField("cpu_ms_per_image", Quotient(t.cpu_ms_per_image(), peer.cpu_ms_per_image()));
    // Mean corner errors over the objects both found: each pipeline's own mean is over the
    // objects it found, and finding harder objects raises it.
    const CommonCornerError common = CornerErrorOverCommonObjects(t, peer);
    json.IntField("common_objects", common.objects)
        .NumberField("corner_error_px_common", common.error_px)
        .NumberField("peer_corner_error_px_common", common.other_error_px)
        .EndObject();
  }
  json.EndObject();

  // {"tuning": {pipeline: value}, "test": {...}} under `key`.
  const auto by_split = [&](std::string_view key, auto value) {
    json.BeginObject(key);
    for (std::string_view split : {kTuningSplit, kTestSplit}) {
      json.BeginObject(split);
      for (const std::string& p : r.pipelines) json.NumberField(p, value(Overall(r, p), split));
      json.EndObject();
    }
    json.EndObject();
  };
  by_split("splits", [](const Tally& t, std::string_view split) {
    return t.recognition_rate(split);
  });
  by_split("split_corner_errors", [](const Tally& t, std::string_view split) {
    return t.mean_corner_error_px(split);
  });

  const ScoreCalibration& calibration = Overall(r, kOurs).calibration;
  json.BeginObject("calibration")
      .StringField("pipeline", kOurs)
      .NumberField("ece", calibration.expected_calibration_error())
      .BeginArray("bins");
  for (int b = 0; b < ScoreCalibration::kBins; ++b) {
    json.BeginObject()
        .NumberField("score_lo", 0.1 * b)
        .NumberField("score_hi", 0.1 * (b + 1))
        .NumberField("precision", calibration.precision(b))
        .NumberField("mean_score", Quotient(calibration.score_sum[b], calibration.count[b]))
        .IntField("n", calibration.count[b])
        .EndObject();
  }
  json.EndArray().EndObject();

  // Keyed by catalogue size: ours' rate and time, and each pipeline's under its name.
  json.BeginObject("catalogue_scaling");
  for (const ConditionResult& c : r.conditions) {
    if (!c.catalogue_scaling) continue;
    json.BeginObject(absl::StrCat(c.catalogue_size));
    if (c.by_pipeline.contains(kOurs)) {
      const Tally& ours = c.by_pipeline.at(kOurs);
      json.NumberField("rate", ours.recognition_rate())
          .NumberField("ms_per_image", ours.ms_per_image())
          .NumberField("false_positive_rate", ours.false_positive_rate());
    }
    for (const auto& [p, t] : c.by_pipeline) WriteTally(json.Key(p), t);
    json.EndObject();
  }
  json.EndObject();

  json.BeginObject("condition_details");
  for (const ConditionResult& c : r.conditions) {
    if (c.catalogue_scaling) continue;
    json.BeginObject(c.name)
        .StringField("suite", c.suite)
        .NumberField("threshold_px", c.threshold_px);
    for (const std::string& p : r.pipelines) WriteTally(json.Key(p), c.by_pipeline.at(p));
    json.EndObject();
  }
  json.EndObject();

  json.BeginObject("run")
      .StringField("command", info.command)
      .BoolField("quick", info.quick)
      .IntField("threads", 1)
      .IntField("synthetic_seed", kSyntheticSeed)
      .BeginArray("suites");
  for (const std::string& s : r.suites_run) json.String(s);
  json.EndArray();
  WritePeer(json.Key("peer"), SiftPeerOptions{});
  WritePeer(json.Key("peer_per_model"), SiftPerModelOptions());
  json.BeginArray("notes");
  for (const std::string& n : r.notes) json.String(n);
  json.EndArray().EndObject();

  json.EndObject();
  return json.str();
}

}  // namespace bench
