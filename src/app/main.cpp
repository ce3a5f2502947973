// hexforge command line: the only code that reads argv, prints to the terminal or exits.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <map>

#include "src/app/commands.hpp"
#include "src/app/exit_codes.hpp"
#include "src/common/errors.hpp"
#include "src/common/text.hpp"

namespace {

int report_error(const char* kind, const std::exception& e, int code) {
  std::fprintf(stderr, "hexforge: %s: %s\n", kind, hf::printable(e.what()).c_str());
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hf::app;
  CLI::App app{"hexforge " HEXFORGE_VERSION
               " - all-hexahedral mesh generator for metal-forming simulation (grid-based double enveloping)"};
  app.set_version_flag("--version", "hexforge " HEXFORGE_VERSION);
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 ok, 1 internal error, 2 usage, 3 bad input, 4 topology (cell too coarse), 5 I/O,\n"
      "            6 mesh written below --min-scaled-jacobian / scenario expectations not met.\n"
      "Run 'hexforge SUBCOMMAND --help' for the options of each subcommand.");

  Commands commands;
  commands.add_to(app);
  if (argc <= 1) {  // a bare "hexforge": show what it can do, not just "a subcommand is required"
    std::fputs(app.help().c_str(), stderr);
    return kUsageError;
  }
  if (argv[1][0] != '-') {  // a word that is no subcommand: name it and the valid ones
    std::string valid;
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands({})) {
      known = known || sub->get_name() == argv[1];
      valid += (valid.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "hexforge: usage error: unknown subcommand '%s'; valid: %s\n",
                   hf::printable(argv[1]).c_str(), valid.c_str());
      return kUsageError;
    }
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kUsageError;
  }

  try {
    return commands.run();
  } catch (const hf::OptionError& e) {
    return report_error("usage error", e, kUsageError);
  } catch (const hf::TopologyError& e) {
    return report_error("topology error", e, kTopologyError);
  } catch (const hf::InputError& e) {
    return report_error("bad input", e, kBadInput);
  } catch (const hf::IoError& e) {
    return report_error("I/O error", e, kIoError);
  } catch (const hf::InvariantError& e) {
    return report_error("internal error (please report)", e, kInternalError);
  } catch (const std::bad_alloc& e) {
    return report_error("out of memory", e, kInternalError);
  } catch (const std::exception& e) {
    return report_error("internal error (please report)", e, kInternalError);
  }
}
