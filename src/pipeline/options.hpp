#pragma once
// One table of the user-facing pipeline options. The CLI makes a --flag of each entry and a
// scenario file accepts each name as a key, so both validate through the same setter, once.
#include <functional>
#include <string>
#include <vector>

#include "src/pipeline/pipeline.hpp"

namespace hf {

struct OptionSpec {
  std::string name;        // "cell-size": the CLI flag without dashes and the scenario key
  std::string value_hint;  // "WORLD", "DEG", "NAME"
  std::string help;        // one line, with the unit, the valid range or names, and the default
  std::function<void(PipelineOptions&, const std::string&)> set;  // throws OptionError
};

const std::vector<OptionSpec>& pipeline_option_specs();

// Throws OptionError for an unknown name (listing the valid ones) or a bad value.
void set_pipeline_option(PipelineOptions& options, const std::string& name, const std::string& value);

// Typed parsing for option values: OptionError names the option and the valid range.
double parse_number_option(const std::string& option, const std::string& text, double lo, double hi);
long parse_integer_option(const std::string& option, const std::string& text, long lo, long hi);
bool parse_bool_option(const std::string& option, const std::string& text);

}  // namespace hf
