#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs a command in a private network namespace whose only interface is loopback, so that DDS
# participants (Cyclone binds its unicast receive sockets to INADDR_ANY whatever the
# configuration says) can reach nothing but 127.0.0.1. Exits 77 (CTest: skipped) when network
# namespaces are unavailable, rather than running on the host's interfaces.
set -u
if ! command -v unshare >/dev/null 2>&1 || ! command -v ip >/dev/null 2>&1; then
  echo "netns_run: unshare or ip (iproute2) missing; skipping a test that needs a loopback-only namespace" >&2
  exit 77
fi
if [ "$(id -u)" = 0 ]; then
  ns=(unshare --net)
else
  ns=(unshare --net --map-root-user)
fi
if ! "${ns[@]}" true 2>/dev/null; then
  echo "netns_run: cannot create a network namespace here; skipping (DDS tests never run on the host's interfaces)" >&2
  exit 77
fi
exec "${ns[@]}" bash -c 'ip link set lo up && exec "$@"' netns_run "$@"
