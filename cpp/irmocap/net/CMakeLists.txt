# net: streaming servers (VRPN, NatNet, VMC, ...) fed from the pipeline without stalling it.
set(net_common_sources stream_server.cc udp_socket.cc)
set(net_vmc_sources vmc_server.cc)  # VMC (OSC over UDP, oscpack)
set(net_natnet_sources natnet_packets.cc natnet_server.cc)  # NatNet 4 (OptiTrack)
set(net_vrpn_sources vrpn_messages.cc vrpn_server.cc)  # VRPN tracker server
irmocap_add_library(net
  SOURCES ${net_common_sources} ${net_vmc_sources} ${net_natnet_sources} ${net_vrpn_sources}
  PUBLIC_DEPS irmocap_skeleton irmocap_util Threads::Threads
  PRIVATE_DEPS ${OSCPACK_LIBRARY}
  PRIVATE_INCLUDE_DIRS ${OSCPACK_INCLUDE_DIR})
