// Fast DDS 2.9.1 calls setsockopt(SO_SNDTIMEO) before every UDP datagram it
// sends (UDPTransportInterface::send), with tv_sec 0 and tv_usec = all the
// time left to the send's blocking deadline in microseconds. Our writers'
// datagrams go out of message groups without one, for which
// RTPSMessageGroup::send sets it 24 h ahead (strace: tv_usec 86399999975),
// which the kernel refuses with EDOM (tv_usec must be under a second) and so
// changes nothing. Every datagram of the stack therefore paid one kernel
// entry for nothing: 40 % of the send path's system calls (strace -c of a
// flight: sensors 8579 sendto, 8579 setsockopt, all EDOM, in 2 s), and a
// kernel entry is what this VM's host slows 5-13x in its episodes (docs/timing.md#attribution).
//
// send_timeout_shim.cpp defines setsockopt in every executable that links
// quad_dds. The executable's definition takes precedence over libc's for the
// library's calls too (ELF symbol interposition). It answers a SO_SNDTIMEO
// whose tv_usec the kernel would refuse as the kernel does for a socket (-1,
// errno EDOM, the socket unchanged) without entering it; every other call
// goes to the kernel unchanged.
#pragma once
#include <cstdint>

namespace quad::dds {

// How many setsockopt calls this process answered without the kernel (the
// node's exit summary prints it: the proof the interposition is in place).
uint64_t send_timeouts_refused();

}  // namespace quad::dds
