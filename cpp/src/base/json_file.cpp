#include "riskplan/base/json_file.hpp"

#include <fstream>
#include <iterator>
#include <stdexcept>

namespace riskplan::base {

nlohmann::json readJsonFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    const std::size_t at = e.byte > 0 ? e.byte - 1 : 0;  // where the parser stopped: inside the bad literal
    for (const std::string c : {"-Infinity", "Infinity", "NaN"})
      for (std::size_t back = 0; back < c.size() && back <= at; ++back)
        if (text.compare(at - back, c.size(), c) == 0)
          throw std::invalid_argument(path + ": not valid JSON: " + c + " is not a JSON number");
    throw std::invalid_argument(path + ": not valid JSON: " + e.what());
  } catch (const nlohmann::json::out_of_range& e) {
    throw std::invalid_argument(path + ": not valid JSON: a number is out of range (" + e.what() + ")");
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(path + ": not valid JSON: " + e.what());
  }
}

}  // namespace riskplan::base
