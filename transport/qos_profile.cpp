// Reads the QoS subset hhadp uses from a Fast DDS XML profiles file
// (deploy/dds/qos.xml), so Cyclone and the in-process transport take their QoS
// from the same file that Fast DDS loads natively. Every profile must state
// reliability, durability, history and resource limits explicitly: the vendors'
// defaults differ (Fast DDS readers default to BEST_EFFORT, Fast writers to
// TRANSIENT_LOCAL, Fast allows only 10 instances), so a profile that relied on
// them would mean different things per vendor.
#include <tinyxml2.h>

#include <cstdlib>
#include <string>

#include "common/error.h"
#include "transport/internal.h"

namespace hhadp::transport_internal {
namespace {

using tinyxml2::XMLElement;

[[noreturn]] void Bad(const std::string& file, const std::string& why) {
  throw InputError("transport.qos_profiles_file = " + file + ": " + why);
}

const XMLElement* FindProfile(const XMLElement* profiles, const char* tag,
                              const std::string& name) {
  for (const XMLElement* e = profiles->FirstChildElement(tag); e != nullptr;
       e = e->NextSiblingElement(tag)) {
    const char* attr = e->Attribute("profile_name");
    if (attr != nullptr && name == attr) return e;
  }
  return nullptr;
}

// The text of the element at `path` (e.g. {"qos", "reliability", "kind"}) below e.
const char* TextAt(const XMLElement* e, std::initializer_list<const char*> path) {
  for (const char* step : path) {
    if (e == nullptr) return nullptr;
    e = e->FirstChildElement(step);
  }
  return e == nullptr ? nullptr : e->GetText();
}

struct ProfileReader {
  const std::string& file;
  const std::string& profile;
  const XMLElement* element;

  std::string Required(std::initializer_list<const char*> path, const char* what) const {
    const char* text = TextAt(element, path);
    if (text == nullptr) Bad(file, "profile '" + profile + "' does not set " + what);
    return text;
  }

  std::int64_t Integer(std::initializer_list<const char*> path, const char* what) const {
    const std::string text = Required(path, what);
    char* end = nullptr;
    const long long value = std::strtoll(text.c_str(), &end, 10);
    if (end == text.c_str() || *end != '\0') {
      Bad(file, "profile '" + profile + "': " + what + " = '" + text + "' is not an integer");
    }
    return value;
  }

  std::int32_t Limit(const char* tag) const {
    const std::int64_t v = Integer({"topic", "resourceLimitsQos", tag}, tag);
    return v <= 0 ? -1 : static_cast<std::int32_t>(v);  // Fast DDS: 0 means unlimited
  }

  void ReadKinds(EndpointQos& q) const {
    const std::string rel = Required({"qos", "reliability", "kind"}, "reliability kind");
    if (rel != "RELIABLE" && rel != "BEST_EFFORT") Bad(file, "unknown reliability " + rel);
    q.reliable = rel == "RELIABLE";
    const std::string dur = Required({"qos", "durability", "kind"}, "durability kind");
    if (dur != "VOLATILE" && dur != "TRANSIENT_LOCAL") Bad(file, "unsupported durability " + dur);
    q.transient_local = dur == "TRANSIENT_LOCAL";
    const std::string hist = Required({"topic", "historyQos", "kind"}, "history kind");
    if (hist != "KEEP_LAST" && hist != "KEEP_ALL") Bad(file, "unknown history kind " + hist);
    q.keep_all = hist == "KEEP_ALL";
  }

  void ReadBlockingTime(EndpointQos& q) const {
    const XMLElement* t = element->FirstChildElement("qos");
    t = t ? t->FirstChildElement("reliability") : nullptr;
    t = t ? t->FirstChildElement("max_blocking_time") : nullptr;
    if (t == nullptr) return;  // keep the 100 ms DDS default
    const ProfileReader sub{file, profile, t};
    const std::int64_t sec = sub.Integer({"sec"}, "max_blocking_time sec");
    const std::int64_t nsec = sub.Integer({"nanosec"}, "max_blocking_time nanosec");
    q.max_blocking_time_ns = sec * 1'000'000'000 + nsec;
  }

  EndpointQos Read() const {
    EndpointQos q;
    ReadKinds(q);
    q.depth = static_cast<std::int32_t>(Integer({"topic", "historyQos", "depth"}, "history depth"));
    q.max_samples = Limit("max_samples");
    q.max_instances = Limit("max_instances");
    q.max_samples_per_instance = Limit("max_samples_per_instance");
    ReadBlockingTime(q);
    if (!q.keep_all && q.depth < 1) Bad(file, "profile '" + profile + "': depth must be >= 1");
    return q;
  }
};

}  // namespace

EndpointQos LoadEndpointQos(const std::string& file, const std::string& profile_name, bool writer) {
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(file.c_str()) != tinyxml2::XML_SUCCESS) {
    Bad(file, std::string("cannot parse XML: ") + doc.ErrorStr());
  }
  const XMLElement* root = doc.RootElement();
  const XMLElement* profiles =
      root != nullptr && std::string(root->Name()) == "profiles"
          ? root
          : (root != nullptr ? root->FirstChildElement("profiles") : nullptr);
  if (profiles == nullptr) Bad(file, "no <profiles> element");
  const char* tag = writer ? "data_writer" : "data_reader";
  const XMLElement* e = FindProfile(profiles, tag, profile_name);
  if (e == nullptr) Bad(file, std::string("no <") + tag + "> profile '" + profile_name + "'");
  return ProfileReader{file, profile_name, e}.Read();
}

}  // namespace hhadp::transport_internal
