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
#include <functional>
#include <memory>
#include <string>
#include <utility>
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
  // An enum field, read and written by name: `names` pairs each value with
  // its spelling in YAML, in `--set key=value` and in config.yaml. The code
  // then compares values, never strings.
  template <typename E>
  void AddEnum(std::string key, E* field, std::vector<std::pair<E, std::string>> names,
               std::string doc) {
    auto slot = std::make_shared<EnumSlot>();
    slot->get = [field, names]() -> std::string {
      for (const auto& [value, name] : names)
        if (*field == value) return name;
      return "(a value with no name)";
    };
    slot->set = [field, names](const std::string& text) {
      for (const auto& [value, name] : names)
        if (name == text) {
          *field = value;
          return true;
        }
      return false;
    };
    std::vector<std::string> allowed;
    for (const auto& [value, name] : names) allowed.push_back(name);
    enum_slots_.push_back(slot);
    fields_.push_back({std::move(key), std::move(doc), slot.get(), 0, 0, std::move(allowed)});
  }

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
  // An enum field's way to its value by name (AddEnum<E>).
  struct EnumSlot {
    std::function<std::string()> get;
    std::function<bool(const std::string&)> set;  // false: not one of the names
  };
  struct Field {
    std::string key;
    std::string doc;
    std::variant<double*, int*, int64_t*, bool*, std::string*, EnumSlot*> ptr;
    double min = 0, max = 0;
    std::vector<std::string> allowed;
  };
  const Field* Find(const std::string& key) const;
  Status SetField(const Field& f, const std::string& value) const;
  Status CheckField(const Field& f) const;
  Status ApplyNode(const YAML::Node& node, const std::string& prefix);
  std::vector<Field> fields_;
  std::vector<std::shared_ptr<EnumSlot>> enum_slots_;  // what the EnumSlot* fields point at
};

}  // namespace tag

#endif  // COMMON_CONFIG_SCHEMA_H_
