// The domain of an option field, written in its field table as an interval in
// mathematical notation: "[0, 1]", "(0, 1e6]", "[1, inf)". One notation and one
// checker for every options table of the core (RoverParams, ControlOptions, AoRrtOptions)
// and, through the bindings (riskplan._core.domain_problem), of Python's
// option dataclasses (riskplan.option_table) and the CLI flags made from them.
#pragma once

#include <string>

namespace riskplan::base {

struct Domain {
  double lo = 0.0;
  double hi = 0.0;
  bool lo_open = false;  ///< "(": lo itself is outside
  bool hi_open = false;  ///< ")": hi itself is outside

  /// Whether v lies in the interval (NaN never does; an infinite bound is always open).
  bool contains(double v) const;
};

/// Parse "[lo, hi]", "(lo, hi]", ...; lo and hi are numbers, "-inf" or "inf". Throws std::logic_error on a
/// malformed table entry (a programming error, not bad input).
Domain parseDomain(const std::string& text);

/// "" when `value` lies in `domain` (interval text), else "must be in <domain>, got <value>".
std::string domainProblem(const std::string& domain, double value);

}  // namespace riskplan::base
