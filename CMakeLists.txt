cmake_minimum_required(VERSION 3.16)
project(quad_dds_testbed VERSION 0.31.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(Catch2 2 REQUIRED)
find_package(OpenSSL REQUIRED)  # DDS-Security pre-flight checks (components/dds/security.cpp)
find_program(FASTDDSGEN fastddsgen REQUIRED)
find_package(nlohmann_json 3 REQUIRED)       # quad-bridge: the Foxglove protocol's JSON
find_package(Boost 1.74 REQUIRED)            # quad-bridge: Boost.Beast (HTTP, WebSocket), header-only

# ---- IDL: generated at build time, in the build tree only -------------------
set(IDL_FILE ${CMAKE_SOURCE_DIR}/idl/quad.idl)
set(IDL_OUT ${CMAKE_BINARY_DIR}/idl_gen)
set(IDL_SOURCES ${IDL_OUT}/quad.cxx ${IDL_OUT}/quadPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${IDL_SOURCES} ${IDL_OUT}/quad.h ${IDL_OUT}/quadPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${IDL_OUT}
  COMMAND ${FASTDDSGEN} -replace -d ${IDL_OUT} ${IDL_FILE}
  DEPENDS ${IDL_FILE}
  COMMENT "fastddsgen idl/quad.idl"
  VERBATIM)
# The types alone need fastcdr (quad.h's bounded strings are a header-only
# template of Fast DDS): quadsim, quad-report and the recorder's collector
# serialize with them and link no Fast DDS. The PubSubTypes (the DDS type
# support) are the DDS layer's.
add_library(quad_idl_types STATIC ${IDL_OUT}/quad.cxx)
target_include_directories(quad_idl_types PUBLIC ${IDL_OUT})
target_link_libraries(quad_idl_types PUBLIC fastcdr)
add_library(quad_idl STATIC ${IDL_OUT}/quadPubSubTypes.cxx)
target_link_libraries(quad_idl PUBLIC quad_idl_types fastrtps fastcdr)
set_target_properties(quad_idl_types quad_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(quad_idl_types PRIVATE -w)
target_compile_options(quad_idl PRIVATE -w)
# The IDL text is embedded for the recorder's omgidl schema.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${IDL_FILE})
file(READ ${IDL_FILE} QUAD_IDL_TEXT)
configure_file(${CMAKE_SOURCE_DIR}/idl/idl_text.hpp.in ${IDL_OUT}/idl_text.hpp @ONLY)

# ---- pure cores (Eigen, no DDS, no clock) -------------------------------------
add_library(quad_common STATIC
  components/common/metrics.cpp
  components/common/flight_metrics.cpp
  components/common/fleet.cpp
  components/common/mixer.cpp)
target_include_directories(quad_common PUBLIC ${CMAKE_SOURCE_DIR}/components)
target_link_libraries(quad_common PUBLIC Eigen3::Eigen)
target_compile_definitions(quad_common PUBLIC QUAD_VERSION="${PROJECT_VERSION}")  # --version (common/cli.hpp)
# The configuration library: profile keys, ranges, YAML files (the only user of yaml-cpp).
add_library(quad_config STATIC components/common/config.cpp)
target_link_libraries(quad_config PUBLIC quad_common yaml-cpp)

add_library(quad_plant STATIC components/plant/vehicle_model.cpp components/plant/disturbance.cpp components/plant/plant.cpp)
target_link_libraries(quad_plant PUBLIC quad_common)
# The other cores, one source each (component:source).
foreach(core sensors:sensors observer:disturbance_observer attitude:attitude_laws position:position_laws
        trajectory:trajectory estimator:ekf)
  string(REPLACE ":" ";" parts ${core})
  list(GET parts 0 c)
  list(GET parts 1 src)
  add_library(quad_${c} STATIC components/${c}/${src}.cpp)
  target_link_libraries(quad_${c} PUBLIC quad_common)
endforeach()

# ---- libraries the tools and the recorder share (no DDS) ------------------------
# IDL <-> core conversions (msgs/convert.hpp), above every core; CDR encoding (cdr/cdr.hpp) below the DDS layer.
add_library(quad_msgs INTERFACE)
target_link_libraries(quad_msgs INTERFACE quad_idl_types quad_common quad_estimator)
find_library(ZSTD_LIBRARY zstd REQUIRED)
add_library(quad_mcap STATIC components/mcap/mcap_writer.cpp components/mcap/mcap_reader.cpp)
target_include_directories(quad_mcap PUBLIC ${CMAKE_SOURCE_DIR}/components)
target_link_libraries(quad_mcap PUBLIC ${ZSTD_LIBRARY})
add_library(quad_summary STATIC components/summary/summary_io.cpp)
target_link_libraries(quad_summary PUBLIC quad_config quad_estimator)

# ---- quadsim: the whole loop in one process (a tool: uses the components) -------
add_library(quad_sim STATIC tools/sim/simulation.cpp tools/sim/mcap_sink.cpp tools/sim/batch.cpp tools/sim/sweep.cpp
  tools/sim/open_loop.cpp tools/sim/fleet_sim.cpp)
target_include_directories(quad_sim PUBLIC ${CMAKE_SOURCE_DIR}/tools)
find_package(Threads REQUIRED)
target_link_libraries(quad_sim PUBLIC Threads::Threads quad_plant quad_sensors quad_observer quad_attitude quad_position quad_trajectory
  quad_estimator quad_msgs quad_mcap quad_summary)

add_executable(quadsim tools/quadsim.cpp)
target_link_libraries(quadsim PRIVATE quad_sim quad_summary)
# The simulation's hot path (the cores, the stages inlined into quad_sim) at
# -O3: about 6 % faster, the same bits (docs/decisions/quadsim-build-flags.md).
foreach(t quad_common quad_plant quad_sensors quad_observer quad_attitude quad_position quad_trajectory
        quad_estimator quad_sim quadsim)
  target_compile_options(${t} PRIVATE $<$<CONFIG:RelWithDebInfo>:-O3>)
endforeach()

# ---- tests -----------------------------------------------------------------------
enable_testing()
include(Catch)
add_library(quad_catch_main STATIC tests/catch_main.cpp)
target_link_libraries(quad_catch_main PUBLIC Catch2::Catch2)

add_executable(core_tests
  tests/unit/config_test.cpp
  tests/unit/vehicle_model_test.cpp
  tests/unit/plant_test.cpp
  tests/unit/mixer_test.cpp
  tests/unit/observer_test.cpp
  tests/unit/laws_test.cpp
  tests/unit/trajectory_test.cpp
  tests/unit/sensors_test.cpp
  tests/unit/metrics_test.cpp
  tests/unit/histogram_test.cpp
  tests/unit/owner_arbiter_test.cpp
  tests/unit/link_model_test.cpp
  tests/unit/estimator_test.cpp
  tests/unit/release_aligner_test.cpp
  tests/unit/slowdown_estimator_test.cpp
  tests/unit/kernel_pass_tracker_test.cpp
  tests/unit/starvation_guard_test.cpp
  tests/unit/stage_agreement_test.cpp
  tests/unit/bridge_protocol_test.cpp
  tests/unit/fleet_test.cpp)
target_link_libraries(core_tests PRIVATE quad_sim quad_bridge quad_catch_main)
catch_discover_tests(core_tests TEST_PREFIX "core: " EXTRA_ARGS --warn NoAssertions)

add_executable(scenario_tests tests/unit/scenario_test.cpp)
target_link_libraries(scenario_tests PRIVATE quad_sim quad_catch_main)
catch_discover_tests(scenario_tests TEST_PREFIX "scenario: " EXTRA_ARGS --warn NoAssertions)

# ---- DDS runtime layer and the distributed nodes --------------------------------
add_library(quad_dds STATIC
  components/dds/runtime.cpp
  components/dds/security.cpp
  components/dds/periodic_loop.cpp
  components/dds/node.cpp
  components/dds/stall_log.cpp
  components/dds/send_timeout_shim.cpp
  components/dds/tick_filter.cpp)
target_link_libraries(quad_dds PUBLIC quad_idl quad_config spdlog::spdlog fastrtps fastcdr pthread PRIVATE OpenSSL::Crypto)
target_compile_definitions(quad_dds PUBLIC QUAD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# One thin node per component, on its core (components/<c>/<c>_node.cpp), in
# one library: quad-<c> runs one of them (vehicle/node_main.cpp), quad-vehicle
# all of a vehicle on one participant (docs/fleet.md#one-process-per-vehicle).
set(QUAD_NODES plant sensors estimator observer attitude position trajectory)
set(node_sources)
foreach(c ${QUAD_NODES})
  list(APPEND node_sources components/${c}/${c}_node.cpp)
endforeach()
add_library(quad_nodes STATIC ${node_sources})
target_link_libraries(quad_nodes PUBLIC quad_dds quad_plant quad_sensors quad_estimator quad_observer quad_attitude
  quad_position quad_trajectory)
foreach(c ${QUAD_NODES})
  string(SUBSTRING ${c} 0 1 first)
  string(TOUPPER ${first} first)
  string(SUBSTRING ${c} 1 -1 rest)
  add_executable(quad-${c} components/vehicle/node_main.cpp)
  target_compile_definitions(quad-${c} PRIVATE QUAD_NODE=k${first}${rest})
  target_link_libraries(quad-${c} PRIVATE quad_nodes)
endforeach()
add_executable(quad-vehicle components/vehicle/vehicle_node.cpp)
target_link_libraries(quad-vehicle PRIVATE quad_nodes quad_record)
add_executable(quad-probe components/probe/probe_node.cpp components/probe/cpu_probe.cpp)
target_link_libraries(quad-probe PRIVATE quad_dds)
add_executable(quad-fleet components/fleet/fleet_node.cpp components/fleet/vehicle_link.cpp)
target_link_libraries(quad-fleet PRIVATE quad_dds)
add_executable(quadctl tools/quadctl.cpp)
target_link_libraries(quadctl PRIVATE quad_dds)
add_library(quad_recorder STATIC components/recorder/flight_collector.cpp components/recorder/recording.cpp)
target_link_libraries(quad_recorder PUBLIC quad_common quad_msgs quad_summary quad_mcap)
# The recorder's body on a node: quad-recorder alone, or a thread of quad-vehicle.
add_library(quad_record STATIC components/recorder/record.cpp)
target_link_libraries(quad_record PUBLIC quad_dds quad_recorder quad_mcap)
add_executable(quad-recorder components/recorder/recorder_node.cpp)
target_link_libraries(quad-recorder PRIVATE quad_record)
# The live view: the Foxglove WebSocket protocol's core (no socket, no DDS) and quad-bridge.
add_library(quad_bridge STATIC components/bridge/bridge_protocol.cpp components/bridge/live_view.cpp)
target_link_libraries(quad_bridge PUBLIC quad_common quad_idl_types nlohmann_json::nlohmann_json)
set(BRIDGE_PAGE ${CMAKE_SOURCE_DIR}/components/bridge/page/index.html)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${BRIDGE_PAGE})
file(READ ${BRIDGE_PAGE} QUAD_PAGE_HTML)
configure_file(${CMAKE_SOURCE_DIR}/components/bridge/bridge_page.hpp.in ${IDL_OUT}/bridge_page.hpp @ONLY)
add_executable(quad-bridge components/bridge/bridge_node.cpp components/bridge/bridge_server.cpp components/bridge/bridge_feed.cpp
               components/bridge/bridge_options.cpp)
target_link_libraries(quad-bridge PRIVATE quad_dds quad_bridge quad_recorder Boost::boost)
add_executable(quad-replay tools/quad_replay.cpp)
target_link_libraries(quad-replay PRIVATE quad_dds quad_mcap quad_sim quad_config)
target_include_directories(quad-replay PRIVATE ${CMAKE_SOURCE_DIR}/components)

# ---- benchmarks (print figures, write JSON; not timed tests) --------------------
add_executable(bench_pingpong bench/bench_pingpong.cpp)
target_link_libraries(bench_pingpong PRIVATE quad_dds)

add_executable(dds_tests tests/dds/endpoints_test.cpp tests/dds/periodic_loop_test.cpp tests/dds/stall_log_test.cpp
  tests/dds/threads_test.cpp tests/dds/loop_logic_test.cpp)
target_link_libraries(dds_tests PRIVATE quad_dds quad_catch_main)
# Real streams at rate, counted: each case alone under ctest -j2.
catch_discover_tests(dds_tests TEST_PREFIX "dds: " TEST_SPEC "~[fifo]" EXTRA_ARGS --warn NoAssertions PROPERTIES RUN_SERIAL TRUE)
add_test(NAME dds.fifo_cases COMMAND bash ${CMAKE_SOURCE_DIR}/tests/dds/fifo_cases.sh)
set_tests_properties(dds.fifo_cases PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE ENVIRONMENT "BUILD_DIR=${CMAKE_BINARY_DIR}")

# ---- quadsim as a tool ----------------------------------------------------------------
add_test(NAME sim.jobs_test COMMAND bash ${CMAKE_SOURCE_DIR}/tests/sim/jobs_test.sh)
set_tests_properties(sim.jobs_test PROPERTIES TIMEOUT 120 ENVIRONMENT "BUILD_DIR=${CMAKE_BINARY_DIR}")
add_test(NAME sim.dask_test COMMAND bash ${CMAKE_SOURCE_DIR}/tests/sim/dask_test.sh)
set_tests_properties(sim.dask_test PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77 ENVIRONMENT "BUILD_DIR=${CMAKE_BINARY_DIR}")
add_test(NAME sim.sweep_test COMMAND bash ${CMAKE_SOURCE_DIR}/tests/sim/sweep_test.sh)
set_tests_properties(sim.sweep_test PROPERTIES TIMEOUT 120 ENVIRONMENT "BUILD_DIR=${CMAKE_BINARY_DIR}")

# ---- static checks ------------------------------------------------------------------
add_test(NAME static.layers_test COMMAND bash ${CMAKE_SOURCE_DIR}/tests/static/layers_test.sh)
set_tests_properties(static.layers_test PROPERTIES ENVIRONMENT "BUILD_DIR=${CMAKE_BINARY_DIR}")
add_test(NAME static.cli_test COMMAND bash ${CMAKE_SOURCE_DIR}/tests/static/cli_test.sh)
set_tests_properties(static.cli_test PROPERTIES ENVIRONMENT "BUILD_DIR=${CMAKE_BINARY_DIR}")
add_test(NAME static.docs_test COMMAND bash ${CMAKE_SOURCE_DIR}/tests/static/docs_test.sh)
set_tests_properties(static.docs_test PROPERTIES TIMEOUT 120 ENVIRONMENT "BUILD_DIR=${CMAKE_BINARY_DIR}")
add_test(NAME static.deploy_lib_test COMMAND bash ${CMAKE_SOURCE_DIR}/tests/static/deploy_lib_test.sh)
set_tests_properties(static.deploy_lib_test PROPERTIES TIMEOUT 60)
add_test(NAME static.watchdog_test COMMAND bash ${CMAKE_SOURCE_DIR}/tests/static/watchdog_test.sh)
set_tests_properties(static.watchdog_test PROPERTIES TIMEOUT 60 ENVIRONMENT "BUILD_DIR=${CMAKE_BINARY_DIR}")

# ---- integration tests: the real processes ------------------------------------
# tests/run.sh runs ctest -j2. An integration test runs alone (RUN_SERIAL) unless
# it is SHARED: it judges no timing the neighbour's start-ups could break, so it
# may run beside one other test, on a stack slot of its own (RESOURCE_GROUPS
# stack:1, tests/stacks.json: its DDS domains and its chain's CPU, lib.sh).
function(quad_integration_test name script)
  cmake_parse_arguments(T "SHARED" "TIMEOUT" "ENV" ${ARGN})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 180)
  endif()
  # lib.sh's watchdog stops the test (and its stack) 20 s before ctest's kill, which reaches only its shell.
  math(EXPR watchdog_s "${T_TIMEOUT} - 20")
  set(env "BUILD_DIR=${CMAKE_BINARY_DIR}" "QUAD_TEST_TIMEOUT_S=${watchdog_s}" ${T_ENV})
  add_test(NAME integration.${name} COMMAND bash ${CMAKE_SOURCE_DIR}/${script})
  set_tests_properties(integration.${name} PROPERTIES TIMEOUT ${T_TIMEOUT} SKIP_RETURN_CODE 77 ENVIRONMENT "${env}")
  if(T_SHARED)
    set_tests_properties(integration.${name} PROPERTIES RESOURCE_GROUPS "stack:1")
  else()
    set_tests_properties(integration.${name} PROPERTIES RUN_SERIAL TRUE)
  endif()
endfunction()
foreach(t hover_test load_test stall_test standby_test replay_test fleet_test vehicle_process_test
        security_flight_test)  # the last: its secure handshakes take a CPU for seconds
  quad_integration_test(${t} tests/integration/${t}.sh)
endforeach()
# In pairs as declared (ctest -j2 starts them in this order on a fresh build).
foreach(t swap_test supervise_test figure8_test fleet_separation_test netns_test estimator_test security_startup_test
        report_test bad_input_test)
  quad_integration_test(${t} tests/integration/${t}.sh TIMEOUT 240 SHARED)
endforeach()
# Its round trip counts every sample of a real stream: alone.
quad_integration_test(mcap_test tests/mcap/mcap_test.sh TIMEOUT 400)
# Squeezes of the chain's CPU, with and without the loops giving way to their starved inputs (two CPUs).
quad_integration_test(starved_test tests/integration/starved_test.sh)
# deploy/softirq.sh on the kernel's ksoftirqd threads (root; skipped without).
quad_integration_test(softirq_test tests/integration/softirq_test.sh TIMEOUT 60)
# One short hover per real-process fault, two at once (~23 s a pair), in two halves so that no entry runs long.
quad_integration_test(kill_matrix_chain tests/integration/kill_matrix_test.sh
  ENV "KILL_MATRIX=sensors estimator observer attitude;QUAD_TEST_NAME=kill_matrix_chain")
quad_integration_test(kill_matrix_rest tests/integration/kill_matrix_test.sh
  ENV "KILL_MATRIX=trajectory position plant_recorder inject;QUAD_TEST_NAME=kill_matrix_rest")
# The live view against a hover, with a Foxglove client and Chromium beside it.
quad_integration_test(bridge_test tests/bridge/bridge_test.sh TIMEOUT 240)

add_executable(mcap_test_publisher tests/mcap/test_publisher.cpp)
target_link_libraries(mcap_test_publisher PRIVATE quad_dds)

add_executable(quad-report tools/quad_report.cpp)
target_link_libraries(quad-report PRIVATE quad_recorder quad_mcap)
target_include_directories(quad-report PRIVATE ${CMAKE_SOURCE_DIR}/components ${CMAKE_SOURCE_DIR}/tools)
target_compile_definitions(quad-report PRIVATE QUAD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The deploy supervisor (no DDS: it must not share its children's failure modes).
add_executable(quad-supervise tools/supervise.cpp)
target_link_libraries(quad-supervise PRIVATE quad_config)

# The netns deployment's link emulator (NFQUEUE: this kernel has no netem qdisc).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(NFQ QUIET IMPORTED_TARGET libnetfilter_queue)
endif()
if(NFQ_FOUND)
  add_executable(quad-link tools/link/quad_link.cpp)
  target_link_libraries(quad-link PRIVATE quad_common PkgConfig::NFQ)
else()
  message(STATUS "libnetfilter_queue not found: quad-link (the netns link emulator) not built")
endif()
# integration.netns_test (two hosts; quad-link, above) is among the SHARED ones.
