// Every repository path that README.md and docs/*.md name exists, so that the docs never
// send a reader to a file that has moved. What counts as a path:
//   - a token (a maximal run of the characters A-Z a-z 0-9 _ . - / * ? < > + @ ~) that
//     starts with a top-level folder of the repository (kTopFolders, e.g. "common/") and
//     either ends with "/" (a folder) or has a file extension in its last part
//     ("common/scenario.h", "deploy/quickstart.sh", "tests/trainer/"). Since "/" belongs
//     to the token, "build/bench/x" or "/etc/hhadp/x" never starts with a top-level
//     folder. Trailing ".,;:" are punctuation, not part of the path;
//   - a token that starts with "../", resolved against the folder of the file;
//   - an upper-case Markdown name such as "MODEL.md" (a doc citing another): it must be
//     in docs/ or at the top level;
//   - the target of a Markdown link or image "](target)", resolved against the folder of
//     the file; the "#anchor" is dropped, and URLs (scheme://, mailto:) are not checked.
// A path with "*", "?" or a placeholder ("<case>") is a glob pattern and must match at
// least one file. Nothing may point outside the repository (no ../shared).
// docs/history/ is a dated record that names old paths on purpose: it is not checked.
#include <glob.h>

#include <array>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

constexpr std::array<std::string_view, 15> kTopFolders = {
    "app",    "bench",     "cmake", "common",  "deploy",    "docs",   "examples", "idl",
    "report", "scenarios", "tests", "trainer", "transport", "worker", ".ci"};

struct Problem {
  std::string where;  // file:line
  std::string path;
  std::string why;
};

bool TokenChar(char c) {
  const auto u = static_cast<unsigned char>(c);
  return std::isalnum(u) != 0 || std::string_view("_.-/*?<>+@~").find(c) != std::string_view::npos;
}

bool StartsWithTopFolder(std::string_view token) {
  for (std::string_view top : kTopFolders)
    if (token.size() > top.size() && token.substr(0, top.size()) == top && token[top.size()] == '/')
      return true;
  return false;
}

// A folder ("x/") or a last part with an extension ("x/y.h", "x/y.*").
bool LooksLikeFileOrFolder(std::string_view token) {
  if (token.back() == '/') return true;
  const std::string_view last = token.substr(token.rfind('/') + 1);
  const auto dot = last.rfind('.');
  return dot != std::string_view::npos && dot > 0 && dot + 1 < last.size();
}

bool IsUpperCaseMarkdownName(std::string_view token) {
  if (token.size() < 4 || token.substr(token.size() - 3) != ".md") return false;
  if (token[0] < 'A' || token[0] > 'Z') return false;
  for (char c : token.substr(0, token.size() - 3))
    if (!((c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-')) return false;
  return true;
}

// "<case>" placeholders become "*"; the result is matched as a glob pattern.
std::string AsPattern(const std::string& path) {
  std::string out;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const auto close = path[i] == '<' ? path.find('>', i) : std::string::npos;
    if (close == std::string::npos) {
      out += path[i];
    } else {
      out += '*';
      i = close;
    }
  }
  return out;
}

bool Exists(const fs::path& absolute) {
  const std::string text = absolute.string();
  if (text.find_first_of("*?") == std::string::npos) return fs::exists(absolute);
  glob_t found{};
  const int rc = glob(text.c_str(), 0, nullptr, &found);
  const bool any = rc == 0 && found.gl_pathc > 0;
  globfree(&found);
  return any;
}

// `path` relative to `base` (a folder inside `root`): empty when it leaves `root`.
fs::path Inside(const fs::path& root, const fs::path& base, const std::string& path) {
  const fs::path full = (base / path).lexically_normal();
  const fs::path rel = full.lexically_relative(root);
  if (rel.empty() || *rel.begin() == "..") return {};
  return full;
}

class Checker {
 public:
  Checker(const fs::path& root, fs::path file)
      : root_(root.lexically_normal()), file_(std::move(file)) {}

  std::vector<Problem> Check(const std::string& text) {
    std::istringstream in(text);
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      where_ = file_.string() + ":" + std::to_string(n);
      CheckTokens(line);
      CheckLinks(line);
    }
    return std::move(problems_);
  }

 private:
  void CheckTokens(const std::string& line) {
    for (std::size_t i = 0; i < line.size();) {
      if (!TokenChar(line[i])) {
        ++i;
        continue;
      }
      std::size_t end = i;
      while (end < line.size() && TokenChar(line[end])) ++end;
      std::string token = line.substr(i, end - i);
      while (!token.empty() &&
             std::string_view(".,;:").find(token.back()) != std::string_view::npos)
        token.pop_back();
      const bool link_target = i >= 2 && line.compare(i - 2, 2, "](") == 0;  // CheckLinks
      if (!token.empty() && !link_target) CheckToken(token);
      i = end;
    }
  }

  void CheckToken(const std::string& token) {
    if (token.rfind("../", 0) == 0) {
      Expect(AsPattern(token), (root_ / file_).parent_path(), token);
    } else if (StartsWithTopFolder(token) && LooksLikeFileOrFolder(token)) {
      Expect(AsPattern(token), root_, token);
    } else if (IsUpperCaseMarkdownName(token)) {
      if (!fs::exists(root_ / "docs" / token) && !fs::exists(root_ / token))
        problems_.push_back({where_, token, "neither in docs/ nor at the top level"});
    }
  }

  void CheckLinks(const std::string& line) {
    for (auto at = line.find("]("); at != std::string::npos; at = line.find("](", at + 2)) {
      const auto close = line.find(')', at + 2);
      if (close == std::string::npos) break;
      std::string target = line.substr(at + 2, close - at - 2);
      target = target.substr(0, target.find_first_of(" #"));
      if (target.empty() || target.find("://") != std::string::npos ||
          target.rfind("mailto:", 0) == 0)
        continue;
      Expect(target, (root_ / file_).parent_path(), target);
    }
  }

  void Expect(const std::string& path, const fs::path& base, const std::string& as_written) {
    const fs::path full = Inside(root_, base, path);
    if (full.empty())
      problems_.push_back({where_, as_written, "points outside the repository"});
    else if (!Exists(full))
      problems_.push_back({where_, as_written, "does not exist"});
  }

  fs::path root_;
  fs::path file_;  // relative to root_
  std::string where_;
  std::vector<Problem> problems_;
};

std::string Read(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// README.md and docs/*.md (not docs/history/), relative to the source folder.
std::vector<fs::path> CheckedDocs(const fs::path& root) {
  std::vector<fs::path> docs = {"README.md"};
  for (const auto& entry : fs::directory_iterator(root / "docs"))
    if (entry.is_regular_file() && entry.path().extension() == ".md")
      docs.push_back(fs::path("docs") / entry.path().filename());
  return docs;
}

std::string Describe(const std::vector<Problem>& problems) {
  std::string out;
  for (const Problem& p : problems) out += "  " + p.where + ": " + p.path + ": " + p.why + "\n";
  return out;
}

const fs::path kRoot = HHADP_SOURCE_DIR;

TEST(DocPaths, EveryPathTheReadmeAndTheDocsNameExists) {
  const std::vector<fs::path> docs = CheckedDocs(kRoot);
  ASSERT_GE(docs.size(), 9u) << "README.md and docs/*.md";
  std::vector<Problem> all;
  for (const fs::path& doc : docs) {
    const std::string text = Read(kRoot / doc);
    ASSERT_FALSE(text.empty()) << doc;
    for (Problem& p : Checker(kRoot, doc).Check(text)) all.push_back(std::move(p));
  }
  EXPECT_TRUE(all.empty()) << "paths that do not exist:\n" << Describe(all);
}

TEST(DocPaths, TheTopLevelFoldersOfTheRuleExist) {
  for (std::string_view top : kTopFolders) EXPECT_TRUE(fs::is_directory(kRoot / top)) << top;
}

// The rule on a text of known paths: it finds the moved header and the link out of the
// repository, and takes build outputs, absolute paths and prose for what they are.
TEST(DocPaths, TheRuleCatchesAMovedHeaderAndALinkOutOfTheRepository) {
  const std::string text =
      "See `trainer/products.h` and common/scenario.h, [the model](MODEL.md), MODEL.md §3.\n"
      "Run build/bench/hhadp_bench_models or /etc/hhadp/worker.env; kubectl logs "
      "deploy/hhadp-coordinator.\n"
      "Files: `scenarios/train/<case>.train.toml`, `trainer/distributed/coordinator.*`, "
      "`trainer/coordinator.*`, tests/app/, [notes](../shared/notes.md), NOTES.md.\n";
  const std::vector<Problem> problems = Checker(kRoot, "docs/X.md").Check(text);
  std::vector<std::string> paths;
  for (const Problem& p : problems) paths.push_back(p.path);
  EXPECT_EQ(paths, (std::vector<std::string>{"trainer/products.h", "trainer/coordinator.*",
                                             "NOTES.md", "../shared/notes.md"}))
      << Describe(problems);
  const std::vector<Problem> readme = Checker(kRoot, "README.md").Check("[x](../shared/y.md)\n");
  ASSERT_EQ(readme.size(), 1u);
  EXPECT_EQ(readme[0].why, "points outside the repository");
}

}  // namespace
