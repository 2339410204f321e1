// ConfigSchema: a typed, validated view of one plain config struct.
//
// Each field is registered once with its dotted key, a pointer into the
// struct, an allowed range and a one-line doc.  The schema then loads YAML
// (rejecting unknown keys, wrong types and out-of-range values with the key
// named), applies `key=value` CLI overrides, validates, and writes the
// resolved config back as YAML for the run folder.
//
//   SimConfig cfg;
//   ConfigSchema schema = SimConfigSchema(cfg);   // binds to cfg
//   Status s = schema.ApplyYaml(YAML::LoadFile("urban.yaml"));
//   s = schema.Override("channel.gbs_pathloss_exponent=3.2");
#ifndef COMMON_CONFIG_SCHEMA_H_
#define COMMON_CONFIG_SCHEMA_H_

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "common/status.h"

namespace YAML {
class Node;
}

namespace tag {

// Parses a YAML file; the error names the file and says whether it could not
// be read or is not valid YAML.
StatusOr<YAML::Node> LoadYamlFile(const std::string& path);

class ConfigSchema {
 public:
  void AddDouble(std::string key, double* field, double min, double max, std::string doc);
  void AddInt(std::string key, int* field, int min, int max, std::string doc);
  void AddInt64(std::string key, int64_t* field, int64_t min, int64_t max, std::string doc);
  void AddBool(std::string key, bool* field, std::string doc);
  void AddEnum(std::string key, std::string* field, std::vector<std::string> allowed,
               std::string doc);

  // Applies every leaf of a YAML mapping; nested mappings give dotted keys.
  Status ApplyYaml(const YAML::Node& root);
  // Parses a YAML file and applies it; the error names the file.
  Status ApplyYamlFile(const std::string& path);
  // Applies one `dotted.key=value` override (value parsed as YAML scalar).
  Status Override(const std::string& assignment);
  Status Set(const std::string& key, const std::string& value);
  // Checks every field against its range (for structs filled in code).
  Status Validate() const;
  // The resolved values as nested YAML, each with its doc as a comment.
  std::string ToYaml() const;
  // The same, nested under a top-level `section:` key.
  std::string ToYamlSection(const std::string& section) const;
  // Markdown table of every key, its range and doc (for the README).
  std::string HelpTable() const;
  bool Has(const std::string& key) const;

 private:
  struct Field {
    std::string key;
    std::string doc;
    std::variant<double*, int*, int64_t*, bool*, std::string*> ptr;
    double min = 0, max = 0;
    std::vector<std::string> allowed;
  };
  const Field* Find(const std::string& key) const;
  Status SetField(const Field& f, const std::string& value) const;
  Status CheckField(const Field& f) const;
  Status ApplyNode(const YAML::Node& node, const std::string& prefix);
  std::vector<Field> fields_;
};

}  // namespace tag

#endif  // COMMON_CONFIG_SCHEMA_H_
