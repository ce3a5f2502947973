#pragma once
// Typed errors thrown by library code. Only src/app prints them and picks the exit code.
// Each carries what is wrong, where (file, element, coordinates) and, where possible, what to try.
#include <stdexcept>
#include <string>

namespace hf {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The user's input is bad: an unreadable or broken surface, a scenario file with an unknown key.
class InputError : public Error {
 public:
  InputError(std::string file, std::string what_is_wrong, std::string where = {}, std::string hint = {})
      : Error(compose(file, what_is_wrong, where, hint)), file_(std::move(file)),
        defect_(std::move(what_is_wrong)), where_(std::move(where)), hint_(std::move(hint)) {}
  const std::string& file() const { return file_; }
  const std::string& defect() const { return defect_; }
  const std::string& where() const { return where_; }
  const std::string& hint() const { return hint_; }

 private:
  static std::string compose(const std::string& file, const std::string& what, const std::string& where,
                             const std::string& hint) {
    std::string s = file.empty() ? what : file + ": " + what;
    if (!where.empty()) s += " (at " + where + ")";
    if (!hint.empty()) s += "; try: " + hint;
    return s;
  }
  std::string file_, defect_, where_, hint_;
};

// The primitive mesh cannot have the domain's topology at this resolution (a wall thinner than
// a cell, a lost component). A kind of bad input for the chosen options: it says where and
// suggests a cell size that would work.
class TopologyError : public InputError {
 public:
  using InputError::InputError;
  TopologyError(std::string what, std::string where, std::string hint, double suggested_cell_size_world)
      : InputError("", std::move(what), std::move(where), std::move(hint)),
        suggested_cell_size_world_(suggested_cell_size_world) {}
  // A cell size that would work, in world units; 0 when none is known.
  double suggested_cell_size_world() const { return suggested_cell_size_world_; }

 private:
  double suggested_cell_size_world_ = 0.0;
};

// An option value outside its valid range or set: names the option and what is valid.
class OptionError : public Error {
 public:
  OptionError(const std::string& option, const std::string& message)
      : Error("option " + option + ": " + message), option_(option) {}
  const std::string& option() const { return option_; }

 private:
  std::string option_;
};

// Reading or writing a file failed at the operating-system level.
class IoError : public Error {
 public:
  using Error::Error;
};

// A stage broke an invariant it promises (e.g. a non-manifold boundary after enveloping).
// This is a bug in hexforge, never the user's fault.
class InvariantError : public Error {
 public:
  using Error::Error;
};

}  // namespace hf
