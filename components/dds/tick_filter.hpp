// Decimation at the writer for the slower consumers of the 1 kHz streams
// (docs/timing.md#deadlines / "Where the CPU goes"): the position controller (200 Hz)
// and the trajectory (100 Hz) used one in 5 or 10 of the measured_state and
// disturbance_estimate samples, yet every sample cost a send, a wake-up and a
// receive. A reader that takes one plant tick in N subscribes through a
// content-filtered topic of this filter class; every participant registers the
// class (Runtime), so Fast DDS 2.9.1 evaluates it at the writer
// (DataWriterImpl / ReaderFilterCollection) and sends nothing the reader would
// drop. The selection is by the sample's plant time, not its seq, so
// measured_state and disturbance_estimate select the same plant ticks.
#pragma once
#include <cmath>
#include <cstdint>

#include <fastdds/dds/topic/IContentFilter.hpp>
#include <fastdds/dds/topic/IContentFilterFactory.hpp>

namespace quad::dds {

inline constexpr const char* kTickFilterClass = "QUAD_PLANT_TICK";
// The one expression of the class; parameters: N, the plant's tick [us], the
// phase (the selected ticks are those with tick % N == phase).
inline constexpr const char* kTickFilterExpression = "every_nth_plant_tick";

// Whether a sample of plant time `sim_time_s` is one of every `every`-th plant
// tick of `tick_us`, at `phase` ticks into each group. Before the flight the
// plant's clock stands at 0: then one sample in `every` by the writer's count (seq).
inline bool tick_selected(double sim_time_s, uint64_t seq, int64_t tick_us, int64_t every, int64_t phase = 0) {
  if (every <= 1 || tick_us <= 0 || !std::isfinite(sim_time_s)) return true;
  if (sim_time_s <= 0.0) return seq % static_cast<uint64_t>(every) == 0;
  const long long tick = std::llround(sim_time_s * 1e6 / static_cast<double>(tick_us));
  return tick % every == phase;
}

class TickFilterFactory : public eprosima::fastdds::dds::IContentFilterFactory {
 public:
  ReturnCode_t create_content_filter(const char* filter_class_name, const char* type_name,
                                     const eprosima::fastdds::dds::TopicDataType* data_type,
                                     const char* filter_expression, const ParameterSeq& filter_parameters,
                                     eprosima::fastdds::dds::IContentFilter*& filter_instance) override;
  ReturnCode_t delete_content_filter(const char* filter_class_name,
                                     eprosima::fastdds::dds::IContentFilter* filter_instance) override;
};

// Evaluations of the filter by the calling thread: at the writer they happen
// inside its write call (what shows that the writer, not the reader, filtered).
uint64_t tick_filter_evaluations_on_this_thread();

// The process's one factory (participants only keep a pointer to it).
TickFilterFactory& tick_filter_factory();

}  // namespace quad::dds
