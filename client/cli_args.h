// The command-line grammar of `recog`: options (--name VALUE, --name=VALUE, switches), then
// operands.
#ifndef RECOGNITION_CLIENT_CLI_ARGS_H_
#define RECOGNITION_CLIENT_CLI_ARGS_H_

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace cli {

struct Args {
  std::map<std::string, std::vector<std::string>> values;  // option -> every value given, in order
  std::set<std::string> switches;                          // switches given
  std::vector<std::string> operands;

  // The last value of `option`, if given.
  std::optional<std::string> Last(const std::string& option) const;
};

// Which options a command takes: names without the leading "--".
struct Grammar {
  std::set<std::string> with_value = {};
  std::set<std::string> switches = {};
  // Stop at the first operand and leave it and what follows as operands (global options before the
  // command); otherwise options and operands may mix, and "--" ends the options.
  bool stop_at_operand = false;
};

// INVALID_ARGUMENT naming the problem for an unknown option, a missing value, or a value given to a
// switch.
absl::StatusOr<Args> ParseArgs(const std::vector<std::string>& argv, const Grammar& grammar);

}  // namespace cli

#endif  // RECOGNITION_CLIENT_CLI_ARGS_H_
