#include "common/config_schema.h"

#include <charconv>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>
#include <sstream>

namespace tag {

void ConfigSchema::AddDouble(std::string key, double* field, double min, double max,
                             std::string doc) {
  fields_.push_back({std::move(key), std::move(doc), field, min, max, {}});
}
void ConfigSchema::AddInt(std::string key, int* field, int min, int max, std::string doc) {
  fields_.push_back({std::move(key), std::move(doc), field, double(min), double(max), {}});
}
void ConfigSchema::AddInt64(std::string key, int64_t* field, int64_t min, int64_t max,
                            std::string doc) {
  fields_.push_back({std::move(key), std::move(doc), field, double(min), double(max), {}});
}
void ConfigSchema::AddBool(std::string key, bool* field, std::string doc) {
  fields_.push_back({std::move(key), std::move(doc), field, 0, 1, {}});
}
void ConfigSchema::AddEnum(std::string key, std::string* field, std::vector<std::string> allowed,
                           std::string doc) {
  fields_.push_back({std::move(key), std::move(doc), field, 0, 0, std::move(allowed)});
}

const ConfigSchema::Field* ConfigSchema::Find(const std::string& key) const {
  for (const Field& f : fields_)
    if (f.key == key) return &f;
  return nullptr;
}

bool ConfigSchema::Has(const std::string& key) const { return Find(key) != nullptr; }

namespace {
std::string RangeText(double min, double max) {
  std::ostringstream os;
  os << "[" << min << ", " << max << "]";
  return os.str();
}
}  // namespace

Status ConfigSchema::CheckField(const Field& f) const {
  return std::visit(
      [&](auto* p) -> Status {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, std::string> || std::is_same_v<T, EnumSlot>) {
          std::string value;
          if constexpr (std::is_same_v<T, EnumSlot>) value = p->get();
          else value = *p;
          for (const auto& a : f.allowed)
            if (value == a) return Status::Ok();
          std::string list;
          for (const auto& a : f.allowed) list += (list.empty() ? "" : ", ") + a;
          return Status::Error("config key '" + f.key + "': '" + value + "' is not one of {" +
                               list + "}");
        } else if constexpr (std::is_same_v<T, bool>) {
          return Status::Ok();
        } else {
          const double v = double(*p);
          if (!std::isfinite(v) || v < f.min || v > f.max) {
            std::ostringstream os;
            os << "config key '" << f.key << "': value " << *p << " is outside "
               << RangeText(f.min, f.max);
            return Status::Error(os.str());
          }
          return Status::Ok();
        }
      },
      f.ptr);
}

Status ConfigSchema::SetField(const Field& f, const std::string& text) const {
  // The text is already one scalar: wrap it, never re-parse it as a YAML
  // document (a stray escape there threw out of the loader: found by
  // tests/fuzz/config_fuzz).
  if (EnumSlot* const* slot = std::get_if<EnumSlot*>(&f.ptr)) {
    if ((*slot)->set(text)) return Status::Ok();
    std::string list;
    for (const auto& a : f.allowed) list += (list.empty() ? "" : ", ") + a;
    return Status::Error("config key '" + f.key + "': '" + text + "' is not one of {" + list +
                         "}");
  }
  const YAML::Node node(text);
  try {
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (!std::is_same_v<T, EnumSlot>) *p = node.as<T>();
        },
        f.ptr);
  } catch (const YAML::Exception&) {
    const char* type = std::visit(
        [](auto* p) -> const char* {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, double>) return "a number";
          if constexpr (std::is_same_v<T, int> || std::is_same_v<T, int64_t>) return "an integer";
          if constexpr (std::is_same_v<T, bool>) return "true or false";
          return "a string";
        },
        f.ptr);
    return Status::Error("config key '" + f.key + "': '" + text + "' is not " + type);
  }
  return CheckField(f);
}

Status ConfigSchema::Set(const std::string& key, const std::string& value) {
  const Field* f = Find(key);
  if (!f) return Status::Error("unknown config key '" + key + "'");
  return SetField(*f, value);
}

Status ConfigSchema::Override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    return Status::Error("override '" + assignment + "' is not of the form key=value");
  return Set(assignment.substr(0, eq), assignment.substr(eq + 1));
}

Status ConfigSchema::ApplyNode(const YAML::Node& node, const std::string& prefix) {
  if (node.IsNull()) return Status::Ok();
  if (!node.IsMap()) {
    const std::string where = prefix.empty() ? "the config root" : "config key '" + prefix + "'";
    return Status::Error(where + " must be a mapping");
  }
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) {  // `? [a, b]: 1` and the like
      const std::string where = prefix.empty() ? "the config root" : "config key '" + prefix + "'";
      return Status::Error(where + " has a key that is not a plain name");
    }
    const std::string name = kv.first.Scalar();
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    if (kv.second.IsMap()) {
      Status s = ApplyNode(kv.second, key);
      if (!s.ok()) return s;
      continue;
    }
    const Field* f = Find(key);
    if (!f) return Status::Error("unknown config key '" + key + "'");
    if (!kv.second.IsScalar())
      return Status::Error("config key '" + key + "' must be a single value");
    Status s = SetField(*f, kv.second.Scalar());
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

Status ConfigSchema::ApplyYaml(const YAML::Node& root) {
  try {
    return ApplyNode(root, "");
  } catch (const YAML::Exception& e) {  // a backstop: no yaml-cpp error escapes a loader
    return Status::Error(std::string("config is not a mapping of plain keys: ") + e.what());
  }
}

StatusOr<YAML::Node> LoadYamlFile(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    return Status::Error("cannot read config file '" + path + "'");
  } catch (const YAML::Exception& e) {
    return Status::Error("config file '" + path + "' is not valid YAML: " + e.what());
  }
}

Status ConfigSchema::ApplyYamlFile(const std::string& path) {
  StatusOr<YAML::Node> root = LoadYamlFile(path);
  if (!root.ok()) return root.status();
  Status s = ApplyYaml(*root);
  if (!s.ok()) return Status::Error(path + ": " + s.message());
  return s;
}

Status ConfigSchema::Validate() const {
  for (const Field& f : fields_) {
    Status s = CheckField(f);
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

namespace {
std::string ValueText(const auto& ptr) {
  return std::visit(
      [](auto* p) -> std::string {
        using T = std::remove_pointer_t<decltype(p)>;
        std::ostringstream os;
        if constexpr (std::is_same_v<T, bool>) {
          os << (*p ? "true" : "false");
        } else if constexpr (requires { p->get(); }) {  // an enum (ConfigSchema::EnumSlot)
          os << p->get();
        } else if constexpr (std::is_same_v<T, double>) {
          // The shortest text that reads back as the same double: 0.1, not
          // 0.10000000000000001.
          char buf[32];
          const auto res = std::to_chars(buf, buf + sizeof(buf), *p, std::chars_format::general);
          os.write(buf, res.ptr - buf);
        } else {
          os << *p;
        }
        return os.str();
      },
      ptr);
}
}  // namespace

std::string ConfigSchema::ToYamlSection(const std::string& section) const {
  std::string out = section + ":\n";
  std::istringstream lines(ToYaml());
  for (std::string l; std::getline(lines, l);) out += "  " + l + "\n";
  return out;
}

std::string ConfigSchema::ToYaml() const {
  // Keys are emitted in registration order, grouped by their dotted prefix.
  std::ostringstream os;
  std::vector<std::string> open;  // currently open path components
  for (const Field& f : fields_) {
    std::vector<std::string> parts;
    std::stringstream ss(f.key);
    for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common])
      ++common;
    open.resize(common);
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      os << std::string(2 * i, ' ') << parts[i] << ":\n";
      open.push_back(parts[i]);
    }
    os << std::string(2 * (parts.size() - 1), ' ') << parts.back() << ": " << ValueText(f.ptr)
       << "  # " << f.doc << "\n";
  }
  return os.str();
}

std::string ConfigSchema::HelpTable() const {
  std::ostringstream os;
  os << "| key | default | range | meaning |\n|---|---|---|---|\n";
  for (const Field& f : fields_) {
    std::string range;
    if (!f.allowed.empty()) {
      for (const auto& a : f.allowed) range += (range.empty() ? "" : " / ") + a;
    } else if (std::holds_alternative<bool*>(f.ptr)) {
      range = "true / false";
    } else {
      range = RangeText(f.min, f.max);
    }
    os << "| `" << f.key << "` | " << ValueText(f.ptr) << " | " << range << " | " << f.doc
       << " |\n";
  }
  return os.str();
}

}  // namespace tag
