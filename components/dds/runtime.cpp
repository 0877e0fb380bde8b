#include "runtime.hpp"
#include "tick_filter.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace quad::dds {

#ifndef QUAD_SOURCE_DIR
#define QUAD_SOURCE_DIR "."
#endif

std::string env_or_source_path(const char* env, const char* relative) {
  if (const char* value = std::getenv(env); value && *value) return value;
  return std::string(QUAD_SOURCE_DIR) + "/" + relative;
}

std::string default_qos_file() { return env_or_source_path("QUAD_QOS_FILE", "deploy/qos/quad_qos.xml"); }

int domain_id_from_env(int fallback) {
  const char* env = std::getenv("QUAD_DOMAIN_ID");
  if (!env || !*env) return fallback;
  char* end = nullptr;
  const long v = std::strtol(env, &end, 10);
  if (*end != '\0' || v < 0 || v > 232)
    throw RuntimeError(std::string("QUAD_DOMAIN_ID='") + env + "': expected an integer in [0, 232]");
  return static_cast<int>(v);
}

namespace {
using RC = ReturnCode_t;
// Fast DDS keeps loaded profiles process-wide; load each file once.
std::mutex g_loaded_mutex;
std::map<std::string, bool> g_loaded;

void load_profiles_once(const std::string& file) {
  std::lock_guard<std::mutex> lock(g_loaded_mutex);
  if (g_loaded.count(file)) return;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw RuntimeError("QoS profile file '" + file + "': not found (set runtime.qos_file or QUAD_QOS_FILE)");
  std::ifstream probe(file);
  if (!probe) throw RuntimeError("QoS profile file '" + file + "': cannot be read");
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(file) != RC::RETCODE_OK)
    throw RuntimeError("QoS profile file '" + file + "': malformed Fast DDS XML (see the parser's message above)");
  g_loaded[file] = true;
}
}  // namespace

Runtime::Runtime(const RuntimeConfig& config) : qos_file_(config.qos_file.empty() ? default_qos_file() : config.qos_file) {
  domain_id_ = config.domain_id;
  if (domain_id_ < 0 || domain_id_ > 232)
    throw RuntimeError("domain id " + std::to_string(domain_id_) + " is invalid: expected [0, 232]");
  vehicle_ = config.vehicle;
  if (!vehicle_.empty()) {
    if (const char* fault = topics::vehicle_name_fault(vehicle_)) throw RuntimeError("vehicle name '" + vehicle_ + "' " + fault);
  }
  load_profiles_once(qos_file_);
  process_stall_log().open_readonly(StallLog::path_for_domain(domain_id_));  // none yet: housekeeping retries
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pqos;
  if (factory->get_participant_qos_from_profile(config.participant_profile, pqos) != RC::RETCODE_OK)
    throw RuntimeError("participant profile '" + config.participant_profile + "' not found in '" + qos_file_ + "'");
  pqos.name(config.participant_name);
  if (config.security.enabled) {
    // Checked here first: Fast DDS would only return no participant.
    grant_ = check_security(config.security);
    watch_security_log();
    add_security_properties(config.security, config.participant_name, pqos.properties());
    security_ = config.security;
  }
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(domain_id_), pqos);
  if (!participant_) {
    std::string why = "cannot create a participant on domain " + std::to_string(domain_id_);
    if (security_.enabled) {
      const std::string sec = last_security_error();
      why += " with DDS-Security identity '" + security_.identity + "'" + (sec.empty() ? "" : ": " + sec);
    }
    throw RuntimeError(why);
  }
  // Every participant knows the decimation filter, so that its writers filter
  // for the readers that use it (tick_filter.hpp).
  if (participant_->register_content_filter_factory(kTickFilterClass, &tick_filter_factory()) != RC::RETCODE_OK)
    throw RuntimeError("cannot register the content filter class " + std::string(kTickFilterClass));
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) throw RuntimeError("cannot create publisher/subscriber");
}

Runtime::~Runtime() {
  if (participant_) {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
}

fdds::Topic* Runtime::topic_for(const char* name, fdds::TypeSupport type) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = topics_.find(name);
  if (it != topics_.end()) return it->second;
  if (type.register_type(participant_) != RC::RETCODE_OK && !participant_->find_type(type.get_type_name()).get())
    throw RuntimeError(std::string("cannot register type ") + type.get_type_name());
  fdds::Topic* t = participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (!t) throw RuntimeError(std::string("cannot create topic '") + name + "'");
  topics_[name] = t;
  return t;
}

fdds::TopicDescription* Runtime::decimated_topic(const char* name, fdds::Topic* topic, const ReaderOptions& options) {
  const std::string cft_name = std::string(name) + "|every_" + std::to_string(options.take_every) + "_ticks_of_" +
                               std::to_string(options.tick_us) + "us_at_" + std::to_string(options.phase);
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = filtered_.find(cft_name);
  if (it != filtered_.end()) return it->second;
  fdds::ContentFilteredTopic* cft = participant_->create_contentfilteredtopic(
      cft_name, topic, kTickFilterExpression,
      {std::to_string(options.take_every), std::to_string(options.tick_us), std::to_string(options.phase)}, kTickFilterClass);
  if (!cft) throw RuntimeError("cannot create the decimated topic '" + cft_name + "'");
  filtered_[cft_name] = cft;
  return cft;
}

std::string Runtime::endpoint_error(const char* topic, bool publish, const char* profile) const {
  const char* verb = publish ? "publish" : "subscribe to";
  if (security_.enabled) {
    const bool granted = publish ? grant_.may_publish(topic) : grant_.may_subscribe(topic);
    const std::string permissions = security_files(security_).permissions;
    if (!granted)
      return "DDS-Security: identity '" + security_.identity + "' may not " + verb + " '" + topic + "' (permissions '" +
             permissions + "'; grants come from deploy/security/access.table)";
    const std::string sec = last_security_error();
    return std::string("cannot ") + verb + " '" + topic + "' with profile '" + profile + "' as DDS-Security identity '" +
           security_.identity + "'" + (sec.empty() ? "" : ": " + sec);
  }
  return std::string("cannot ") + verb + " '" + topic + "' with profile '" + profile + "'";
}

fdds::DataWriterQos Runtime::writer_qos(const char* profile) const {
  fdds::DataWriterQos qos;
  if (publisher_->get_datawriter_qos_from_profile(profile, qos) != RC::RETCODE_OK)
    throw RuntimeError(std::string("data_writer profile '") + profile + "' not found in '" + qos_file_ + "'");
  return qos;
}

fdds::DataReaderQos Runtime::reader_qos(const char* profile) const {
  fdds::DataReaderQos qos;
  if (subscriber_->get_datareader_qos_from_profile(profile, qos) != RC::RETCODE_OK)
    throw RuntimeError(std::string("data_reader profile '") + profile + "' not found in '" + qos_file_ + "'");
  return qos;
}

}  // namespace quad::dds

namespace quad::dds {

void check_dds_deadline(const TopicSpec& spec, const eprosima::fastrtps::Duration_t& configured, const char* profile) {
  if (!has_dds_deadline(configured)) return;  // ours only (the 1 kHz streams)
  if (effective_deadline_ns(configured) == spec.deadline_ns) return;
  char text[256];
  std::snprintf(text, sizeof text,
                "QoS profile '%s' gives '%s' a DDS deadline of %.1f ms, which Fast DDS enforces as %.0f ms; the topic's "
                "documented deadline is %.0f ms (configure documented + 0.9 ms, components/dds/topics.hpp)",
                profile, spec.name, (configured.seconds * 1e9 + configured.nanosec) * 1e-6,
                effective_deadline_ns(configured) * 1e-6, spec.deadline_ns * 1e-6);
  throw RuntimeError(text);
}

}  // namespace quad::dds
