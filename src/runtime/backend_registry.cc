#include "runtime/backend_registry.h"

#include <stdexcept>

#include "common/error.h"

namespace vsds::runtime {

bool BackendEntry::is_prefix() const { return name.find(':') != std::string::npos; }

bool BackendEntry::Matches(const std::string& spec) const {
  if (!is_prefix()) return spec == name;
  // "udp://" matches "udp://HOST:PORT" (the factory checks the rest).
  return spec.compare(0, name.size(), name) == 0;
}

void BackendRegistry::Add(BackendEntry entry) {
  if (entry.name.empty() || !entry.factory) {
    throw std::logic_error("BackendRegistry::Add: a backend needs a name and a factory");
  }
  for (const BackendEntry& e : entries_) {
    if (e.name == entry.name) {
      throw std::logic_error("BackendRegistry::Add: backend '" + entry.name + "' registered twice");
    }
  }
  entries_.push_back(std::move(entry));
}

const BackendEntry* BackendRegistry::Find(const std::string& spec) const {
  for (const BackendEntry& e : entries_) {
    if (e.Matches(spec)) return &e;
  }
  return nullptr;
}

std::string BackendRegistry::Check(const std::string& spec) const {
  if (Find(spec) != nullptr) return "";
  return "--rig '" + spec + "': expected " + UsageList();
}

std::unique_ptr<RigBackend> BackendRegistry::Create(const BackendRequest& request) const {
  const BackendEntry* e = Find(request.spec);
  if (e == nullptr) throw InputError(Check(request.spec));
  return e->factory(request);
}

std::string BackendRegistry::UsageList() const {
  std::string s;
  for (size_t i = 0; i < entries_.size(); ++i) {
    if (i > 0) s += i + 1 == entries_.size() ? " or " : ", ";
    s += entries_[i].usage;
  }
  return s;
}

std::string BackendRegistry::HelpText() const {
  std::string s;
  for (const BackendEntry& e : entries_) s += "  " + e.usage + "  " + e.help + "\n";
  return s;
}

std::string BackendRegistry::MarkdownTable() const {
  std::string s = "| `--rig` | backend |\n|---|---|\n";
  for (const BackendEntry& e : entries_) s += "| `" + e.usage + "` | " + e.help + " |\n";
  return s;
}

}  // namespace vsds::runtime
