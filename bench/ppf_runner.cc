#include "bench/ppf_runner.h"

#include <algorithm>
#include <chrono>
#include <functional>
#include <memory>
#include <opencv2/core/utility.hpp>
#include <sstream>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "bench/json_writer.h"
#include "bench/ppf_datasets.h"
#include "bench/ppf_opencv_pipeline.h"
#include "bench/ppf_pcl_pipeline.h"
#include "bench/ppf_pipeline.h"
#include "bench/ppf_scenes.h"
#include "bench/ppf_ours_pipeline.h"

namespace bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// What one pipeline learns and the evaluation knows about it.
struct BenchModel {
  std::string name;
  vision::OrientedCloud cloud;
  double diameter = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Symmetry symmetry;
};

struct SceneData {
  std::string name;
  vision::OrientedCloud cloud;
  std::vector<TruthInstance> truth;
};

struct CaseSource {
  int model = 0;
  std::function<SceneData()> make;  // synthetic scenes are rendered when their turn comes
};

struct BenchSet {
  std::string name;
  std::vector<BenchModel> models;
  std::vector<CaseSource> cases;  // grouped by model
};

struct Pipelines {
  std::vector<std::unique_ptr<PpfPipeline>> list;
};

// Learns each model once per pipeline (timed), warms each pipeline up on the model's first scene
// (untimed: first-touch page faults and lazy tables should not be charged to one case), then runs
// every pipeline on every case, one after the other on the same cloud.
PpfSetResult RunSet(const BenchSet& set, Pipelines& pipelines, PpfBenchResult* result,
                    bool record_cases, std::ostream& progress) {
  const Clock::time_point start = Clock::now();
  PpfSetResult out;
  out.name = set.name;
  for (int m = 0; m < static_cast<int>(set.models.size()); ++m) {
    const BenchModel& model = set.models[m];
    std::vector<const CaseSource*> cases;
    for (const CaseSource& c : set.cases) {
      if (c.model == m) cases.push_back(&c);
    }
    if (cases.empty()) continue;
    std::vector<const vision::OrientedCloud*> others;
    for (int o = 0; o < static_cast<int>(set.models.size()); ++o) {
      if (o != m) others.push_back(&set.models[o].cloud);
    }
    std::vector<bool> learned;
    for (auto& p : pipelines.list) {
      if (const absl::Status s = p->LearnOthers(others); !s.ok()) {
        result->learn[std::string(p->name())].failures.push_back(
            absl::StrCat(set.name, "/", model.name, " (the others): ", s.ToString()));
        learned.push_back(false);
        continue;
      }
      const Clock::time_point t = Clock::now();
      const absl::Status s = p->Learn(model.cloud);
      const double seconds = Seconds(t);
      PpfLearnStats& stats = result->learn[std::string(p->name())];
      learned.push_back(s.ok());
      if (!s.ok()) {
        stats.failures.push_back(absl::StrCat(set.name, "/", model.name, ": ", s.ToString()));
        continue;
      }
      ++stats.models;
      stats.seconds += seconds;
      if (std::optional<int64_t> b = p->model_bytes()) {
        ++stats.with_bytes;
        stats.bytes += static_cast<double>(*b);
      }
    }
    EvalCase eval;
    eval.set = set.name;
    eval.object = model.name;
    eval.diameter = model.diameter;
    eval.centroid = model.centroid;
    eval.symmetry = model.symmetry;
    for (size_t k = 0; k < cases.size(); ++k) {
      const SceneData scene = cases[k]->make();
      eval.scene = scene.name;
      eval.truth = scene.truth;
      for (size_t p = 0; p < pipelines.list.size(); ++p) {
        PpfPipeline& pipeline = *pipelines.list[p];
        const std::string name(pipeline.name());
        if (k == 0 && learned[p]) (void)pipeline.Recognize(scene.cloud);  // warm-up
        // A model that could not be learned is never found: its cases count as misses.
        absl::StatusOr<std::vector<Hypothesis>> hyps = std::vector<Hypothesis>{};
        double ms = NAN;
        if (learned[p]) {
          const Clock::time_point t = Clock::now();
          hyps = pipeline.Recognize(scene.cloud);
          ms = 1e3 * Seconds(t);
        }
        if (!hyps.ok()) {
          result->notes.push_back(absl::StrCat(name, " failed on ", set.name, "/", model.name, "/",
                                               scene.name, ": ", hyps.status().ToString()));
          hyps = std::vector<Hypothesis>{};
        }
        const CaseScore score = ScoreCase(eval, *hyps, pipeline.decisive());
        out.by_pipeline[name].Add(score, model.diameter, ms);
        out.by_object[model.name][name].Add(score, model.diameter, ms);
        if (record_cases) {
          result->cases.push_back(
              {name, set.name, model.name, scene.name, score, model.diameter, ms});
        }
      }
    }
  }
  out.seconds = Seconds(start);
  std::string line = absl::StrFormat(
      "[ppf] %-12s %4d cases %6.1f s", set.name,
      out.by_pipeline.empty() ? 0 : out.by_pipeline.begin()->second.cases, out.seconds);
  for (const auto& [name, t] : out.by_pipeline) {
    line += absl::StrFormat(" | %s rate %.2f fp %.2f %.0f ms", name, t.recognition_rate(),
                            t.false_positive_rate(), t.ms_per_case());
  }
  progress << line << std::endl;
  return out;
}

BenchModel FromSceneObject(const SceneObject& o) {
  return {o.name, o.model, o.diameter, o.centroid, o.symmetry};
}

BenchModel FromRealModel(const RealModel& m) {
  return {m.name, m.cloud, m.diameter, m.centroid, Symmetry{}};
}

// `catalogue` must outlive the set's cases (they render on demand).
BenchSet SyntheticSet(const std::string& name, const std::vector<SceneObject>* catalogue,
                      const std::vector<int>& targets, uint64_t seed_base, int per_count,
                      int absent, double noise, int tag) {
  BenchSet set;
  set.name = name;
  for (const SceneObject& o : *catalogue) set.models.push_back(FromSceneObject(o));
  for (int target : targets) {
    for (const SceneSpec& spec : SceneSpecs(target, seed_base, per_count, absent, noise, tag)) {
      set.cases.push_back({target, [catalogue, spec] {
                             SyntheticScene s = RenderScene(*catalogue, spec);
                             SceneData d;
                             d.name = absl::StrCat("seed", spec.seed, "_n", spec.instances,
                                                   spec.bin ? "_bin" : "_table");
                             d.cloud = std::move(s.cloud);
                             for (const PlacedObject& o : s.objects) {
                               if (o.is_target) d.truth.push_back({o.pose, o.occlusion});
                             }
                             return d;
                           }});
    }
  }
  return set;
}

BenchSet RealBenchSet(const RealSet& real) {
  BenchSet set;
  set.name = real.name;
  for (const RealModel& m : real.models) set.models.push_back(FromRealModel(m));
  auto scenes = std::make_shared<std::vector<RealScene>>(real.scenes);
  for (const RealCase& c : real.cases) {
    set.cases.push_back(
        {c.model, [scenes, c] {
           return SceneData{(*scenes)[c.scene].name, (*scenes)[c.scene].cloud, c.truth};
         }});
  }
  return set;
}

bool Wanted(const PpfBenchOptions& options, const std::string& name) {
  return std::find(options.pipelines.begin(), options.pipelines.end(), name) !=
         options.pipelines.end();
}

Pipelines MainPipelines(const PpfBenchOptions& options, PpfBenchResult* result) {
  Pipelines p;
  if (Wanted(options, "ours")) p.list.push_back(MakeOursPpfPipeline("ours"));
  if (Wanted(options, "opencv")) p.list.push_back(MakeOpenCvPpfPipeline("opencv"));
  // Only when asked for by name: the peer trained as its sample trains it (0.025 of the diameter,
  // the mode that finds the parasaurolophus first in rs1; minutes per model on other sets).
  if (Wanted(options, "opencv-sample")) {
    p.list.push_back(MakeOpenCvPpfPipeline(
        "opencv-sample", {.sampling_step = 0.025, .distance_step = 0.025}));
  }
  // Only when asked for by name: PCL's PPFRegistration, a second peer (one pose per scene).
  if (Wanted(options, "pcl")) p.list.push_back(MakePclPpfPipeline("pcl"));
  // Only when asked for by name: ablations (clusters refined by votes alone, no close-occlusion
  // term, background planes kept as evidence) and ours searching the set's whole catalogue in
  // every scene.
  if (Wanted(options, "ours-by-votes")) {
    p.list.push_back(MakeOursPpfPipeline("ours-by-votes", {.prescored_clusters = 0}));
  }
  if (Wanted(options, "ours-catalogue")) {
    p.list.push_back(MakeOursPpfPipeline("ours-catalogue", {.whole_catalogue = true}));
  }
  if (Wanted(options, "ours-without-close-occlusion")) {
    p.list.push_back(
        MakeOursPpfPipeline("ours-without-close-occlusion", {.close_occlusion_penalty = 0}));
  }
  if (Wanted(options, "ours-with-planes")) {
    p.list.push_back(
        MakeOursPpfPipeline("ours-with-planes", {.remove_background_planes = false}));
  }
  for (const auto& q : p.list) {
    result->pipelines.emplace_back(q->name());
    result->decisive[std::string(q->name())] = q->decisive();
  }
  return p;
}

void AddSet(PpfSetResult set, PpfBenchResult* result) {
  for (const auto& [name, t] : set.by_pipeline) result->overall[name].Add(t);
  result->sets.push_back(std::move(set));
}

void RunSweep(const PpfBenchOptions& options, const std::vector<BenchSet>& sets,
              PpfBenchResult* result, std::ostream& progress) {
  struct Config {
    std::unique_ptr<PpfPipeline> pipeline;
    PpfSweepPoint point;
  };
  std::vector<Config> configs;
  for (double ddist : {0.025, 0.04, 0.05, 0.07}) {
    for (int srp : {2, 5, 10}) {
      if (!Wanted(options, "ours")) break;
      configs.push_back(
          {MakeOursPpfPipeline("ours", {.sampling_distance = ddist, .reference_stride = srp}),
           {"ours", ddist, "srp", static_cast<double>(srp), {}, 0}});
    }
    for (double step : {1.0 / 5, 1.0 / 10, 1.0 / 40}) {
      if (!Wanted(options, "opencv")) break;
      OpenCvPpfOptions o;
      o.sampling_step = ddist;
      o.distance_step = ddist;
      o.scene_distance = ddist;
      o.scene_sample_step = step;
      configs.push_back({MakeOpenCvPpfPipeline("opencv", o),
                         {"opencv", ddist, "relative_scene_sample_step", step, {}, 0}});
    }
  }
  for (Config& c : configs) {
    Pipelines one;
    one.list.push_back(std::move(c.pipeline));
    PpfBenchResult scratch;
    std::ostringstream quiet;
    for (const BenchSet& s : sets) {
      const PpfSetResult r = RunSet(s, one, &scratch, false, quiet);
      for (const auto& [name, t] : r.by_pipeline) c.point.tally.Add(t);
    }
    const PpfLearnStats& learn = scratch.learn[c.point.pipeline];
    c.point.learn_s = learn.models > 0 ? learn.seconds / learn.models : NAN;
    progress << absl::StrFormat(
                    "[ppf] sweep %-6s ddist %.3f %s %.3f: rate %.2f, %.0f ms, "
                    "learn %.2f s",
                    c.point.pipeline, c.point.ddist, c.point.scene_parameter, c.point.scene_value,
                    c.point.tally.recognition_rate(), c.point.tally.ms_per_case(), c.point.learn_s)
             << std::endl;
    result->sweep.push_back(c.point);
  }
}

}  // namespace

absl::StatusOr<PpfBenchResult> RunPpfBench(const PpfBenchOptions& options, std::ostream& progress) {
  const Clock::time_point start = Clock::now();
  // One thread for each pipeline's own work: OpenCV's parallel_for_ (surface_matching here has no
  // OpenMP) and ours through PpfMatchOptions::threads.
  cv::setNumThreads(1);
  PpfBenchResult result;
  Pipelines pipelines = MainPipelines(options, &result);

  if (!options.model.empty()) {
    result.single_case = true;
    absl::StatusOr<RealSet> real =
        LoadSingleCase(options.model, options.scene, options.gt, options.metres_per_unit);
    if (!real.ok()) return real.status();
    AddSet(RunSet(RealBenchSet(*real), pipelines, &result, true, progress), &result);
    result.seconds = Seconds(start);
    return result;
  }

  const uint64_t seed_base = options.tuning ? kTuningSeedBase : kTestSeedBase;
  const int per_count = options.quick ? kQuickScenesPerCount : kScenesPerCount;
  const int absent =
      options.quick ? kQuickAbsentScenes : std::clamp(options.absent_scenes, 0, kMaxAbsentScenes);
  result.seeds = absl::StrFormat("%s seeds %d-%d", options.tuning ? "tuning" : "test", seed_base,
                                 seed_base + 2 * per_count + absent - 1);

  const std::vector<SceneObject> primitives = MakePrimitives();
  absl::StatusOr<std::vector<SceneObject>> household = MakeHousehold(options.shared_data);
  auto all_targets = [](size_t n) {
    std::vector<int> t(n);
    for (size_t i = 0; i < n; ++i) t[i] = static_cast<int>(i);
    return t;
  };
  // Quick: two targets a set (curved ones: OpenCV's training is slowest on planar faces, whose
  // identical pair features pile up in its hash table).
  const std::vector<int> primitive_targets =
      options.quick ? std::vector<int>{1, 2} : all_targets(primitives.size());
  // OpenCV's trainModel takes minutes per primitive (identical features of planar and
  // rotationally symmetric faces pile up in its hash-table chains), beyond a smoke test's
  // minute: --quick runs the primitives with ours (and its variants) alone and says so.
  Pipelines quick_primitives;
  if (options.quick) {
    for (auto& p : pipelines.list) {
      if (p->name().starts_with("ours")) quick_primitives.list.push_back(std::move(p));
    }
    result.notes.push_back("--quick: the peers skip the primitives (OpenCV's training takes "
                           "minutes per primitive model)");
  }
  AddSet(RunSet(SyntheticSet("primitives", &primitives, primitive_targets, seed_base, per_count,
                             absent, kPrimitivesNoise, 1),
                options.quick ? quick_primitives : pipelines, &result, true, progress),
         &result);
  if (options.quick) {
    // Back into the report order: ours first.
    std::vector<std::unique_ptr<PpfPipeline>> rest = std::move(pipelines.list);
    pipelines.list = std::move(quick_primitives.list);
    for (auto& p : rest) {
      if (p != nullptr) pipelines.list.push_back(std::move(p));
    }
  }
  if (household.ok()) {
    const std::vector<int> household_targets =
        options.quick ? std::vector<int>{1, 4} : all_targets(household->size());
    AddSet(RunSet(SyntheticSet("household", &*household, household_targets, seed_base, per_count,
                               absent, kHouseholdNoise, 2),
                  pipelines, &result, true, progress),
           &result);
  } else {
    result.notes.push_back("household skipped: " + household.status().ToString());
  }

  absl::StatusOr<RealSet> mian = LoadMianRs1(options.shared_data, options.opencv_surface_data,
                                             options.quick, options.quick ? "parasaurolophus" : "");
  if (mian.ok()) {
    for (const std::string& n : mian->notes) result.notes.push_back(n);
    AddSet(RunSet(RealBenchSet(*mian), pipelines, &result, true, progress), &result);
  } else {
    result.notes.push_back("mian_rs1 skipped: " + mian.status().ToString());
  }
  if (!options.quick) {
    if (absl::StatusOr<RealSet> rs22 =
            LoadMianRs22(options.shared_data, options.opencv_surface_data);
        rs22.ok()) {
      for (const std::string& n : rs22->notes) result.notes.push_back(n);
      AddSet(RunSet(RealBenchSet(*rs22), pipelines, &result, true, progress), &result);
    } else {
      result.notes.push_back("mian_rs22 skipped: " + rs22.status().ToString());
    }
  }
  if (absl::StatusOr<RealSet> stanford = LoadStanford(options.shared_data); stanford.ok()) {
    for (const std::string& n : stanford->notes) result.notes.push_back(n);
    if (options.quick) stanford->cases.resize(1);
    AddSet(RunSet(RealBenchSet(*stanford), pipelines, &result, true, progress), &result);
  } else {
    result.notes.push_back("stanford skipped: " + stanford.status().ToString());
  }
  if (mian.ok()) {
    absl::StatusOr<RealSet> absent_set = LoadRealAbsent(options.shared_data, *mian);
    if (absent_set.ok()) {
      for (const std::string& n : absent_set->notes) result.notes.push_back(n);
      AddSet(RunSet(RealBenchSet(*absent_set), pipelines, &result, true, progress), &result);
    } else {
      result.notes.push_back("real_absent skipped: " + absent_set.status().ToString());
    }
  }

  if (options.sweep) {
    // Tuning seeds only: the sweep is for choosing options. Two objects per synthetic set, two
    // scenes of each instance count.
    std::vector<BenchSet> sweep_sets;
    sweep_sets.push_back(SyntheticSet("primitives", &primitives, {1, 4}, kTuningSeedBase, 2, 0,
                                      kPrimitivesNoise, 1));
    if (household.ok()) {
      sweep_sets.push_back(SyntheticSet("household", &*household, {0, 4}, kTuningSeedBase, 2, 0,
                                        kHouseholdNoise, 2));
    }
    if (absl::StatusOr<RealSet> small =
            LoadMianRs1(options.shared_data, options.opencv_surface_data, true);
        small.ok()) {
      sweep_sets.push_back(RealBenchSet(*small));
    }
    RunSweep(options, sweep_sets, &result, progress);
  }
  result.seconds = Seconds(start);
  return result;
}

namespace {

std::string Pct(double v) { return std::isfinite(v) ? absl::StrFormat("%.1f%%", 100 * v) : "-"; }
std::string Num(double v, int decimals) {
  return std::isfinite(v) ? absl::StrFormat("%.*f", decimals, v) : "-";
}

}  // namespace

void PrintPpfTable(const PpfBenchResult& r, std::ostream& out) {
  out << "3D recognition (PPF): rate = first reported pose correct (t < diam/10, R < 12 deg,\n"
         "symmetry-aware) over cases showing the object; 2-inst = the seed's 100/50/0 score on\n"
         "two-instance scenes; fp = cases without the object with any reported pose.\n"
         "ours reports the detections it marks present; opencv is not decisive: every returned\n"
         "pose counts as reported, so its fp rate is ~100 % by construction.\n";
  if (!r.seeds.empty()) out << "Synthetic scenes: " << r.seeds << ".\n";
  out << "\n";
  std::string header = absl::StrFormat("%-14s %-18s %5s", "set", "object", "cases");
  for (const std::string& p : r.pipelines) {
    header +=
        absl::StrFormat(" | %-6s %6s %6s %6s %6s %8s", p, "1-inst", "2-inst", "rate", "fp", "ms");
  }
  out << header << "\n" << std::string(header.size(), '-') << "\n";
  for (const PpfSetResult& s : r.sets) {
    auto line = [&](const std::string& object, const std::map<std::string, PpfTally>& by) {
      std::string l = absl::StrFormat("%-14s %-18s %5d", s.name, object,
                                      by.empty() ? 0 : by.begin()->second.cases);
      for (const std::string& p : r.pipelines) {
        const auto it = by.find(p);
        const PpfTally t = it == by.end() ? PpfTally{} : it->second;
        l += absl::StrFormat(" | %-6s %6s %6s %6s %6s %8s", "", Pct(t.one_instance_rate()),
                             Pct(t.two_instance_rate()), Pct(t.recognition_rate()),
                             Pct(t.false_positive_rate()), Num(t.ms_per_case(), 0));
      }
      out << l << "\n";
    };
    for (const auto& [object, by] : s.by_object) line(object, by);
    line("(all)", s.by_pipeline);
  }

  out << "\nOverall\n" << absl::StrFormat("%-34s", "");
  for (const std::string& p : r.pipelines) out << absl::StrFormat("%16s", p);
  out << "\n";
  auto row = [&](const std::string& label, auto value) {
    out << absl::StrFormat("%-34s", label);
    for (const std::string& p : r.pipelines) {
      const auto it = r.overall.find(p);
      out << absl::StrFormat("%16s", it == r.overall.end() ? "-" : value(p, it->second));
    }
    out << "\n";
  };
  row("cases", [](auto&, const PpfTally& t) { return absl::StrCat(t.cases); });
  row("recognition rate", [](auto&, const PpfTally& t) { return Pct(t.recognition_rate()); });
  row("  occlusion < 84 %",
      [](auto&, const PpfTally& t) { return Pct(t.recognition_rate_lt84()); });
  row("  first pose correct, any flag", [](auto&, const PpfTally& t) {
    return Pct(static_cast<double>(t.first_any_correct) / t.present_cases);
  });
  row("false-positive rate", [](auto&, const PpfTally& t) { return Pct(t.false_positive_rate()); });
  row("instance-count accuracy", [&](const std::string& p, const PpfTally& t) {
    return r.decisive.at(p) ? Pct(t.instance_count_accuracy()) : std::string("n/a");
  });
  row("translation error (% diam)",
      [](auto&, const PpfTally& t) { return Num(t.translation_error_pct(), 2); });
  row("rotation error (deg)",
      [](auto&, const PpfTally& t) { return Num(t.rotation_error_deg(), 2); });
  row("ms per object and scene", [](auto&, const PpfTally& t) { return Num(t.ms_per_case(), 1); });
  row("learn s per model", [&](const std::string& p, const PpfTally&) {
    const auto it = r.learn.find(p);
    return it == r.learn.end() || it->second.models == 0
               ? std::string("-")
               : Num(it->second.seconds / it->second.models, 2);
  });
  row("model KiB", [&](const std::string& p, const PpfTally&) {
    const auto it = r.learn.find(p);
    return it == r.learn.end() || it->second.with_bytes == 0
               ? std::string("n/a")
               : Num(it->second.bytes / it->second.with_bytes / 1024, 0);
  });

  if (r.single_case) {
    out << "\nCase\n";
    for (const PpfCaseRecord& c : r.cases) {
      out << absl::StrFormat("%-8s %-20s %-8s t %6s %% diam, R %6s deg, %8.1f ms\n", c.pipeline,
                             c.object, c.score.recognised ? "correct" : "wrong",
                             Num(100 * c.score.first_error.translation / c.diameter, 2),
                             Num(c.score.first_error.rotation_deg, 2), c.ms);
    }
  }
  if (!r.sweep.empty()) {
    out << "\nSweep (tuning scenes + Mian rs1 12k): recall vs ms per object and scene\n";
    for (const PpfSweepPoint& s : r.sweep) {
      out << absl::StrFormat("%-7s ddist %.3f %-27s %6.3f  rate %6s  %9s ms  learn %6s s\n",
                             s.pipeline, s.ddist, s.scene_parameter, s.scene_value,
                             Pct(s.tally.recognition_rate()), Num(s.tally.ms_per_case(), 1),
                             Num(s.learn_s, 2));
    }
  }
  for (const auto& [p, learn] : r.learn) {
    for (const std::string& f : learn.failures) out << "learn failed: " << p << " " << f << "\n";
  }
  for (const std::string& n : r.notes) out << "note: " << n << "\n";
  out << absl::StrFormat("\n%.0f s in all\n", r.seconds);
}

std::string PpfJson(const PpfBenchResult& r, const std::string& command, bool quick) {
  JsonWriter j;
  j.BeginObject().StringField("suite", "ppf");
  j.BeginObject("pipelines");
  for (const std::string& p : r.pipelines) {
    const auto it = r.overall.find(p);
    const PpfTally t = it == r.overall.end() ? PpfTally{} : it->second;
    const bool decisive = r.decisive.at(p);
    const auto learn = r.learn.find(p);
    j.BeginObject(p);
    j.NumberField("recognition_rate", t.recognition_rate());
    j.NumberField("recognition_rate_lt84", t.recognition_rate_lt84());
    j.NumberField("false_positive_rate", t.false_positive_rate());
    j.Key("instance_count_accuracy");
    if (decisive) {
      j.Number(t.instance_count_accuracy());
    } else {
      j.Null();  // it returns as many poses as it is asked for
    }
    j.NumberField("translation_error_pct_diam", t.translation_error_pct());
    j.NumberField("rotation_error_deg", t.rotation_error_deg());
    j.NumberField("ms_per_object_scene", t.ms_per_case());
    const bool has_learn = learn != r.learn.end() && learn->second.models > 0;
    j.NumberField("learn_s", has_learn ? learn->second.seconds / learn->second.models : NAN);
    j.Key("model_bytes");
    if (learn != r.learn.end() && learn->second.with_bytes > 0) {
      j.Number(learn->second.bytes / learn->second.with_bytes);
    } else {
      j.Null();
    }
    j.BoolField("decisive", decisive);
    j.IntField("cases", t.cases);
    j.NumberField(
        "first_pose_correct_any_flag",
        t.present_cases > 0 ? static_cast<double>(t.first_any_correct) / t.present_cases : NAN);
    j.BeginObject("sets");
    for (const PpfSetResult& s : r.sets) {
      const auto st = s.by_pipeline.find(p);
      if (st == s.by_pipeline.end()) continue;
      j.BeginObject(s.name);
      j.NumberField("one_instance", st->second.one_instance_rate());
      j.NumberField("two_instances", st->second.two_instance_rate());
      j.NumberField("recognition_rate", st->second.recognition_rate());
      j.NumberField("false_positive_rate", st->second.false_positive_rate());
      j.NumberField("ms_per_object_scene", st->second.ms_per_case());
      j.IntField("cases", st->second.cases);
      j.BeginObject("objects");
      for (const auto& [object, by] : s.by_object) {
        const auto ot = by.find(p);
        if (ot == by.end()) continue;
        j.BeginObject(object)
            .NumberField("one_instance", ot->second.one_instance_rate())
            .NumberField("two_instances", ot->second.two_instance_rate())
            .NumberField("false_positive_rate", ot->second.false_positive_rate())
            .EndObject();
      }
      j.EndObject().EndObject();
    }
    j.EndObject();
    j.EndObject();
  }
  j.EndObject();
  if (!r.cases.empty()) {
    j.BeginArray("cases");
    for (const PpfCaseRecord& c : r.cases) {
      j.BeginObject()
          .StringField("pipeline", c.pipeline)
          .StringField("set", c.set)
          .StringField("object", c.object)
          .StringField("scene", c.scene)
          .BoolField("correct", c.score.recognised)
          .IntField("instances", c.score.instances)
          .IntField("reported", c.score.reported)
          .BoolField("false_positive", c.score.false_positive)
          .NumberField("translation_error_pct_diam",
                       100 * c.score.first_error.translation / c.diameter)
          .NumberField("rotation_error_deg", c.score.first_error.rotation_deg)
          .NumberField("ms", c.ms);
      j.BeginArray("hypotheses");
      for (const CaseScore::Decision& d : c.score.decisions) {
        j.BeginObject()
            .NumberField("margin", d.margin)
            .BoolField("present", d.present)
            .BoolField("on_instance", d.on_instance)
            .NumberField("close_occlusion", d.close_occlusion)
            .EndObject();
      }
      j.EndArray().EndObject();
    }
    j.EndArray();
  }
  if (!r.sweep.empty()) {
    j.BeginArray("sweep");
    for (const PpfSweepPoint& s : r.sweep) {
      j.BeginObject()
          .StringField("pipeline", s.pipeline)
          .NumberField("ddist", s.ddist)
          .NumberField(s.scene_parameter, s.scene_value)
          .NumberField("recognition_rate", s.tally.recognition_rate())
          .NumberField("ms_per_object_scene", s.tally.ms_per_case())
          .NumberField("learn_s", s.learn_s)
          .IntField("cases", s.tally.cases)
          .EndObject();
    }
    j.EndArray();
  }
  j.StringField("seeds", r.seeds);
  j.StringField("command", command);
  j.BoolField("quick", quick);
  j.NumberField("seconds", r.seconds);
  j.BeginArray("notes");
  for (const std::string& n : r.notes) j.String(n);
  j.EndArray();
  j.EndObject();
  return j.str();
}

}  // namespace bench
