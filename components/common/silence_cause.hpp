// Why an input fell silent, when the machine explains it: the node knows the
// machine (its stall log), a stage only asks. Pure interface.
#pragma once

namespace quad {

class SilenceCause {
 public:
  virtual ~SilenceCause() = default;
  // True, with the stall that covered the silence [ms], when the machine
  // stalled for all of it but the input's deadline (so that without the
  // stall it would not even have been a deadline miss).
  virtual bool machine_stall_ms(double* stall_ms) const = 0;
};

}  // namespace quad
