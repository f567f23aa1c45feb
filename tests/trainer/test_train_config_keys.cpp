// The one table of training-file keys in docs/FORMATS.md ("Training file (TOML)") held
// against the configuration's field lists: every key documented, nothing documented
// that is not a key, and each documented default the default of Case 1 (tied groups)
// and, where the row gives two ("tied / per-group"), of Case 2.
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/json_archive.h"
#include "common/scenario.h"
#include "trainer/learning/train_config.h"

namespace hhadp {
namespace {

struct DocRow {
  std::string key;  // "table.key"
  std::string default_text;
};

std::vector<DocRow> DocumentedKeys() {
  std::ifstream in(std::string(HHADP_SOURCE_DIR) + "/docs/FORMATS.md");
  EXPECT_TRUE(in.good()) << "docs/FORMATS.md";
  std::string line;
  bool inside = false;
  std::vector<DocRow> rows;
  static const std::regex row(R"(^\| `\[(\w+)\]` \| `(\w+)` \| ([^|]*) \|)");
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) inside = line == "## Training file (TOML)";
    std::smatch m;
    if (inside && std::regex_search(line, m, row)) {
      std::string d = m[3].str();
      while (!d.empty() && d.back() == ' ') d.pop_back();
      rows.push_back({m[1].str() + "." + m[2].str(), d});
    }
  }
  return rows;
}

// "table.key" -> value, from the configuration's JSON (one level of tables).
std::map<std::string, nlohmann::ordered_json> Fields(const TrainConfig& config) {
  std::map<std::string, nlohmann::ordered_json> out;
  const nlohmann::ordered_json all = FieldsToJson(config);
  for (const auto& [table, keys] : all.items())
    for (const auto& [key, value] : keys.items()) out[table + "." + key] = value;
  return out;
}

Scenario Load(const char* name) {
  return LoadScenario(std::string(HHADP_SOURCE_DIR) + "/scenarios/" + name);
}

// A documented default as JSON: numbers, booleans, quoted strings and number lists.
// Anything else (prose) returns null and is not compared.
nlohmann::json Parse(std::string text) {
  for (auto [from, to] : {std::pair<std::string, std::string>{"−", "-"}}) {
    for (auto p = text.find(from); p != std::string::npos; p = text.find(from))
      text.replace(p, from.size(), to);
  }
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    return nullptr;
  }
}

bool SameValue(const nlohmann::json& doc, const nlohmann::ordered_json& field) {
  if (doc.is_number() && field.is_number()) return doc.get<double>() == field.get<double>();
  if (doc.is_array() && field.is_array() && doc.size() == field.size()) {
    for (size_t i = 0; i < doc.size(); ++i)
      if (!SameValue(doc[i], field[i])) return false;
    return true;
  }
  return doc.dump() == nlohmann::json::parse(field.dump()).dump();
}

TEST(TrainConfigKeys, TheDocsTableListsEveryKeyAndNoOther) {
  const auto fields = Fields(DefaultTrainConfig(Load("case1.toml")));
  const std::vector<DocRow> rows = DocumentedKeys();
  ASSERT_GT(rows.size(), 20u) << "the table of docs/FORMATS.md was not found";
  std::set<std::string> documented;
  for (const DocRow& r : rows) {
    EXPECT_TRUE(documented.insert(r.key).second) << r.key << " is listed twice";
    EXPECT_TRUE(fields.count(r.key)) << r.key << " is documented but is not a key";
  }
  for (const auto& [key, value] : fields)
    EXPECT_TRUE(documented.count(key)) << key << " is a key but not in docs/FORMATS.md";
}

TEST(TrainConfigKeys, TheDocumentedDefaultsAreTheDefaults) {
  const auto tied = Fields(DefaultTrainConfig(Load("case1.toml")));
  const auto per_group = Fields(DefaultTrainConfig(Load("case2.toml")));
  int compared = 0;
  for (const DocRow& r : DocumentedKeys()) {
    if (!tied.count(r.key)) continue;  // the first test reports it
    const auto slash = r.default_text.find(" / ");
    const std::string first =
        slash == std::string::npos ? r.default_text : r.default_text.substr(0, slash);
    const nlohmann::json a = Parse(first);
    if (!a.is_null()) {
      EXPECT_TRUE(SameValue(a, tied.at(r.key)))
          << r.key << ": documented " << first << ", Case 1 default " << tied.at(r.key).dump();
      ++compared;
    }
    const nlohmann::json b =
        slash == std::string::npos ? a : Parse(r.default_text.substr(slash + 3));
    if (!b.is_null()) {
      EXPECT_TRUE(SameValue(b, per_group.at(r.key)))
          << r.key << ": documented " << r.default_text << ", Case 2 default "
          << per_group.at(r.key).dump();
    }
  }
  EXPECT_GT(compared, 30);
}

}  // namespace
}  // namespace hhadp
