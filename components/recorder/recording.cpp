#include "recording.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "../summary/summary_io.hpp"
#include "idl_text.hpp"

namespace quad::recorder {

std::vector<const TopicSpec*> flight_topics(bool with_estimator) {
  std::vector<const TopicSpec*> all;
  for (const TopicSpec* t : topics::kFlight)
    if (with_estimator || (t != &topics::kMocap && t != &topics::kEstimatorStatus)) all.push_back(t);
  return all;
}

std::vector<const TopicSpec*> choose_topics(const std::string& topic_list) {
  const std::vector<const TopicSpec*> all = flight_topics(true);
  if (topic_list.empty()) return all;
  std::vector<const TopicSpec*> chosen;
  std::stringstream ss(topic_list);
  std::string name;
  while (std::getline(ss, name, ',')) {
    auto it = std::find_if(all.begin(), all.end(), [&](const TopicSpec* t) { return name == t->name; });
    if (it == all.end()) throw std::invalid_argument("--topics: unknown topic '" + name + "'");
    chosen.push_back(*it);
  }
  return chosen;
}

bool open_recording(mcap::McapWriter* writer, const std::string& out_dir, const Profile& p, const std::vector<const TopicSpec*>& topics,
                    const std::vector<const TopicSpec*>& chosen, std::vector<int>* channels, std::string* error) {
  try {
    summary::make_directories(out_dir);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  if (!writer->open(out_dir + "/recording.mcap", "zstd", 1 << 20, error)) return false;
  writer->add_metadata("run", summary::run_metadata(p, "distributed"));  // first: a recording cut short keeps its profile
  std::map<std::string, uint16_t> schemas;
  for (const TopicSpec* t : topics) {
    const bool wanted = std::find(chosen.begin(), chosen.end(), t) != chosen.end();
    if (wanted && !schemas.count(t->type_name)) schemas[t->type_name] = writer->add_schema(t->type_name, "omgidl", kIdlText);
    channels->push_back(wanted ? writer->add_channel(schemas[t->type_name], t->name, "cdr", {{"qos_profile", t->reader_profile}}) : -1);
  }
  return true;
}

bool close_recording(mcap::McapWriter* writer, const Profile& p, const std::vector<const TopicSpec*>& topics,
                     const std::vector<TopicCount>& counts, const std::vector<int>& channels) {
  std::map<std::string, std::string> md;
  for (size_t i = 0; i < topics.size(); ++i) {
    if (channels[i] < 0) continue;
    const std::string name = topics[i]->name;
    md[name + ".received"] = std::to_string(counts[i].received);
    md[name + ".lost"] = std::to_string(counts[i].lost);
    md[name + ".missed_at_start"] = std::to_string(counts[i].missed_at_start);
    md[name + ".dropped_by_recorder"] = std::to_string(counts[i].dropped_by_recorder);
  }
  writer->add_metadata("recorder_counts", md);
  return writer->close();
}

}  // namespace quad::recorder
