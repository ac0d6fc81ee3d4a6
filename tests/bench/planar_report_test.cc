#include "bench/planar_report.h"

#include <sstream>

#include <gtest/gtest.h>

namespace bench {
namespace {

// Regression: a run of catalogue-scaling suites alone (`recog-bench planar --suite catalogue_20`)
// left the overall tallies empty, and the report's lookup of them threw std::out_of_range.
TEST(PlanarReport, ReportsARunOfCatalogueScalingSuitesAlone) {
  PlanarBenchResult r;
  r.pipelines = {"ours", "paper", "sift"};
  r.suites_run = {"catalogue_20"};
  ConditionResult c{"catalogue_20", "catalogue_20", 5, true, 20, {}};
  Tally t;
  t.scenes = 2;
  t.objects = 1;
  t.recognised = 1;
  t.ms_sum = 80;
  c.by_pipeline["ours"] = t;
  c.by_pipeline["sift"] = t;
  r.conditions.push_back(c);
  std::ostringstream table;
  PrintPlanarTable(r, table);
  EXPECT_NE(table.str().find("Planar recognition"), std::string::npos);
  const std::string json = PlanarJson(r, {"recog-bench planar --suite catalogue_20", false});
  EXPECT_NE(json.find("\"catalogue_scaling\""), std::string::npos);
  EXPECT_NE(json.find("\"20\""), std::string::npos);
}

}  // namespace
}  // namespace bench
