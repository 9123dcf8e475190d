#!/bin/sh
# Runs a test binary inside a private network namespace whose loopback carries 127.0.0.1 and
# 127.0.0.2 (one Aravis fake GigE Vision camera per address; see FIELD-NOTES.md). Where no
# namespace can be made (no util-linux unshare, not root), the binary still runs and its tests
# skip with the reason in IRMOCAP_NETNS_SKIP.
if ! command -v unshare >/dev/null 2>&1; then
  IRMOCAP_NETNS_SKIP="util-linux unshare not found: cannot make a private network namespace" exec "$@"
fi
if ! unshare -n true 2>/dev/null; then
  IRMOCAP_NETNS_SKIP="unshare -n failed (needs root or user namespaces)" exec "$@"
fi
exec unshare -n sh -c 'ip link set lo up && ip addr add 127.0.0.2/8 dev lo && IRMOCAP_NETNS=1 exec "$@"' run_in_netns "$@"
