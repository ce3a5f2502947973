// hexforge command line: the only code that reads argv, prints to the terminal or exits.
#include <CLI/CLI.hpp>
#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"hexforge " HEXFORGE_VERSION " - all-hexahedral mesh generator for metal-forming simulation"};
  app.set_version_flag("--version", "hexforge " HEXFORGE_VERSION);
  app.require_subcommand(0, 1);
  CLI11_PARSE(app, argc, argv);
  if (app.get_subcommands().empty()) std::cout << app.help();
  return 0;
}
