// Presenting planar bench results: a table for people, JSON for machines.
#ifndef RECOGNITION_BENCH_PLANAR_REPORT_H_
#define RECOGNITION_BENCH_PLANAR_REPORT_H_

#include <ostream>
#include <string>

#include "bench/planar_runner.h"

namespace bench {

// Run facts recorded beside the figures.
struct RunInfo {
  std::string command;  // as typed
  bool quick = false;
};

void PrintPlanarTable(const PlanarBenchResult& result, std::ostream& out);

// {"suite": "planar", "pipelines": {...}, "conditions": {...}, ...}; the first three keys and the
// four metrics of every pipeline are a contract (scripts/plot_planar.py and CI read them).
std::string PlanarJson(const PlanarBenchResult& result, const RunInfo& info);

}  // namespace bench

#endif  // RECOGNITION_BENCH_PLANAR_REPORT_H_
