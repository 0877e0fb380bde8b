#include "tick_filter.hpp"

#include <cstdlib>
#include <cstring>

#include "cdr/cdr.hpp"

namespace quad::dds {
namespace {

using eprosima::fastdds::dds::IContentFilter;
using RC = eprosima::fastrtps::types::ReturnCode_t;
thread_local uint64_t evaluations = 0;

// final: deleted as itself by the factory (IContentFilter has no virtual destructor).
class TickFilter final : public IContentFilter {
 public:
  int64_t every = 1, tick_us = 1000, phase = 0;
  // Runs at the writer, in its write call, once per matched filtered reader.
  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo&, const GUID_t&) const override {
    ++evaluations;
    cdr::RawHeader h;
    if (!cdr::parse_header(payload.data, payload.length, &h)) return true;  // not ours to drop
    return tick_selected(h.sim_time, h.seq, tick_us, every, phase);
  }
};

bool parse_count(const char* text, int64_t min, int64_t* out) {
  if (!text || !*text) return false;
  char* end = nullptr;
  const long long v = std::strtoll(text, &end, 10);
  if (*end != '\0' || v < min || v > 1'000'000'000LL) return false;
  *out = v;
  return true;
}

}  // namespace

RC TickFilterFactory::create_content_filter(const char* filter_class_name, const char*,
                                            const eprosima::fastdds::dds::TopicDataType*, const char* filter_expression,
                                            const ParameterSeq& filter_parameters, IContentFilter*& filter_instance) {
  if (std::strcmp(filter_class_name, kTickFilterClass) != 0) return RC::RETCODE_BAD_PARAMETER;
  // nullptr: only the parameters change (an update).
  if (filter_expression && std::strcmp(filter_expression, kTickFilterExpression) != 0) return RC::RETCODE_BAD_PARAMETER;
  int64_t every = 0, tick_us = 0, phase = 0;
  if (filter_parameters.length() != 3 || !parse_count(filter_parameters[0], 1, &every) ||
      !parse_count(filter_parameters[1], 1, &tick_us) || !parse_count(filter_parameters[2], 0, &phase) || phase >= every)
    return RC::RETCODE_BAD_PARAMETER;
  auto* filter = filter_instance ? static_cast<TickFilter*>(filter_instance) : new TickFilter;
  filter->every = every;
  filter->tick_us = tick_us;
  filter->phase = phase;
  filter_instance = filter;
  return RC::RETCODE_OK;
}

RC TickFilterFactory::delete_content_filter(const char* filter_class_name, IContentFilter* filter_instance) {
  if (std::strcmp(filter_class_name, kTickFilterClass) != 0) return RC::RETCODE_BAD_PARAMETER;
  delete static_cast<TickFilter*>(filter_instance);
  return RC::RETCODE_OK;
}

uint64_t tick_filter_evaluations_on_this_thread() { return evaluations; }

TickFilterFactory& tick_filter_factory() {
  static TickFilterFactory factory;
  return factory;
}

}  // namespace quad::dds
