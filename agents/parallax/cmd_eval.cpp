// `parallax eval RUN_DIR [--out DIR]`: evaluate a run folder → report.json + report.html.
#include <iostream>

#include "command.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/eval/alignment.hpp"
#include "parallax/report/report.hpp"

namespace parallax::cli {
namespace {

const CommandRegistrar kEval{Command{
    "eval", "Evaluate a run folder: report.json (idl/report.proto) and a self-contained report.html",
    [](CLI::App& sub) -> std::function<int()> {
      struct Args {
        std::string run_dir, out_dir;
        report::EvalOptions options;
        std::string rpe_unit = "m";
      };
      auto args = std::make_shared<Args>();
      sub.add_option("RUN_DIR", args->run_dir, "run folder written by `parallax run` (has run.json)")->required();
      sub.add_option("--out", args->out_dir, "output folder (default: RUN_DIR)");
      sub.add_option("--t-max-diff", args->options.association.max_diff_s,
                     "max |Δt| when associating estimate and ground truth stamps [s] (evo --t_max_diff)")
          ->capture_default_str();
      sub.add_option("--t-offset", args->options.association.offset_s,
                     "offset added to the estimate's stamps [s] (evo --t_offset)")
          ->capture_default_str();
      sub.add_option("--rpe-delta", args->options.rpe_delta, "RPE segment length")->capture_default_str();
      sub.add_option("--rpe-unit", args->rpe_unit, "RPE delta unit: m or frames")
          ->check(CLI::IsMember({"m", "frames"}))
          ->capture_default_str();
      sub.add_option("--match-px", args->options.match_criterion.max_pixel_error,
                     "a match is correct within this many pixels of the truth")
          ->capture_default_str();
      sub.add_option("--match-m", args->options.match_criterion.max_position_error_m,
                     "3-D criterion (no human camera file): correct within this distance [m]")
          ->capture_default_str();
      return [args]() {
        args->options.rpe_unit = args->rpe_unit == "frames" ? eval::DeltaUnit::kFrames : eval::DeltaUnit::kMetres;
        const report::RunSummary s = report::evaluate_run(args->run_dir, args->out_dir, args->options);
        std::cout << s.text();
        std::cout << "wrote " << s.report_json.string() << "\n";
        if (!s.errors.empty()) {
          std::cerr << "parallax eval: " << s.errors.size()
                    << " error(s): results of this run are lost (listed above and in the report)\n";
          return kExitFailure;
        }
        return kExitOk;
      };
    }}};

}  // namespace
}  // namespace parallax::cli
