#include "client/cli_args.h"

#include <cstddef>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace cli {

std::optional<std::string> Args::Last(const std::string& option) const {
  auto it = values.find(option);
  if (it == values.end() || it->second.empty()) return std::nullopt;
  return it->second.back();
}

absl::StatusOr<Args> ParseArgs(const std::vector<std::string>& argv, const Grammar& grammar) {
  Args args;
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& arg = argv[i];
    const bool is_option = arg.size() > 2 && arg.starts_with("--");
    if (arg == "--" && !grammar.stop_at_operand) {
      args.operands.insert(args.operands.end(), argv.begin() + static_cast<ptrdiff_t>(i) + 1,
                           argv.end());
      break;
    }
    if (!is_option) {
      if (grammar.stop_at_operand) {
        args.operands.assign(argv.begin() + static_cast<ptrdiff_t>(i), argv.end());
        break;
      }
      args.operands.push_back(arg);
      continue;
    }
    const size_t eq = arg.find('=');
    const std::string name = arg.substr(2, eq == std::string::npos ? std::string::npos : eq - 2);
    if (grammar.switches.contains(name)) {
      if (eq != std::string::npos) {
        return absl::InvalidArgumentError(absl::StrCat("--", name, " takes no value"));
      }
      args.switches.insert(name);
    } else if (grammar.with_value.contains(name)) {
      if (eq != std::string::npos) {
        args.values[name].push_back(arg.substr(eq + 1));
      } else if (i + 1 < argv.size()) {
        args.values[name].push_back(argv[++i]);
      } else {
        return absl::InvalidArgumentError(absl::StrCat("--", name, " needs a value"));
      }
    } else {
      return absl::InvalidArgumentError(absl::StrCat("unknown option --", name));
    }
  }
  return args;
}

}  // namespace cli
