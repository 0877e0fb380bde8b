// main() of quad-<component>: QUAD_NODE names its entry of vehicle/nodes.hpp.
#include "vehicle/nodes.hpp"

int main(int argc, char** argv) { return quad::dds::run_component(argc, argv, quad::nodes::QUAD_NODE); }
