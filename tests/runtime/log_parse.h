#pragma once
// Reads a runtime CSV log back (metadata, header, numeric rows) for the tests: "readable" means
// every row has the header's column count and every cell parses as a number (nan allowed).
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace vsds::runtime::testing {

struct ParsedRunLog {
  std::map<std::string, std::string> meta;  // "# key: value"
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  bool readable = true;
  std::string problem;
  int Col(const std::string& name) const {
    for (size_t i = 0; i < columns.size(); ++i)
      if (columns[i] == name) return int(i);
    return -1;
  }
  double At(size_t row, const std::string& name) const {
    return rows.at(row).at(size_t(Col(name)));
  }
};

inline ParsedRunLog ParseRunLog(const std::string& path) {
  ParsedRunLog p;
  std::ifstream in(path);
  if (!in) {
    p.readable = false;
    p.problem = "cannot open " + path;
    return p;
  }
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '#') {
      const size_t colon = line.find(": ");
      if (colon != std::string::npos) p.meta[line.substr(2, colon - 2)] = line.substr(colon + 2);
      continue;
    }
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    if (p.columns.empty()) {
      p.columns = cells;
      continue;
    }
    if (cells.size() != p.columns.size()) {
      p.readable = false;
      p.problem = "ragged row " + std::to_string(p.rows.size());
      return p;
    }
    std::vector<double> row;
    for (const std::string& cell : cells) {
      try {
        size_t used = 0;
        row.push_back(std::stod(cell, &used));
        if (used != cell.size()) throw std::invalid_argument(cell);
      } catch (const std::exception&) {
        p.readable = false;
        p.problem = "bad cell '" + cell + "'";
        return p;
      }
    }
    p.rows.push_back(row);
  }
  return p;
}

}  // namespace vsds::runtime::testing
