#!/usr/bin/env bash
# Print colcon's `--packages-skip NAME...` for the given workspace packages that the underlay
# already provides, so an installed package is used instead of the workspace's stand-in
# (src/tf2_msgs builds tf2_msgs only for underlays without it, such as the PyPI wheels).
#
#   scripts/underlay_skips.sh tf2_msgs        (after sourcing the underlay)
#
# A package is provided when a prefix on AMENT_PREFIX_PATH has it in its ament index; prefixes
# inside this workspace's install/ do not count (a previous build of the stand-in is not an
# underlay). Prints nothing when every package must be built; always exits 0.
set -u
install_dir="$(cd "$(dirname "$0")/.." && pwd)/install"
skipped=()
for package in "$@"; do
  IFS=':' read -r -a prefixes <<< "${AMENT_PREFIX_PATH:-}"
  for prefix in "${prefixes[@]}"; do
    case "$prefix" in
      ''|"$install_dir"|"$install_dir"/*) continue ;;
    esac
    if [ -e "$prefix/share/ament_index/resource_index/packages/$package" ]; then
      skipped+=("$package")
      break
    fi
  done
done
if [ "${#skipped[@]}" -gt 0 ]; then
  echo "--packages-skip ${skipped[*]}"
fi
exit 0
