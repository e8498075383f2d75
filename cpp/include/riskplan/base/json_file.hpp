// Reading a JSON file strictly, the one reader of the core (scenarios,
// conformal sets and options through io::readJsonFile, model files through
// dynamics::loadModelFile). What JSON does not have is refused with the words
// of Python's reader (riskplan.files.parse_json): NaN / Infinity "is not a
// JSON number", a number past double range "is out of range".
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace riskplan::base {

/// The parsed document; std::invalid_argument "<path>: cannot open" or "<path>: not valid JSON: ...".
nlohmann::json readJsonFile(const std::string& path);

}  // namespace riskplan::base
