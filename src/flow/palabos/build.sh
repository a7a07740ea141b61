#!/usr/bin/env bash
# Builds this deck's Palabos permeability program: ./build.sh  (then ./run.sh)
# Needs Debian's libplb-dev (Palabos 1.5), libopenmpi-dev and libeigen3-dev; installs them with
# apt-get when missing and allowed. Palabos 1.5's headers need one fix for a current g++: in
# multiGrid/coarseGridProcessors3D.hh, vector::assign is called with three iterators
# (indices.assign(begin, first, last)); a patched copy of the headers goes to ./include.
set -euo pipefail
cd "$(dirname "$0")"
missing=()
for p in libplb-dev libopenmpi-dev libeigen3-dev openmpi-bin; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "build.sh: install ${missing[*]} first (sudo apt-get install ${missing[*]})" >&2
    exit 2
  fi
fi
rm -rf include && mkdir -p include && cp -r /usr/include/palabos include/
sed -i 's|indices.assign(indices.begin(),rhs.indices.begin(),rhs.indices.end());|indices.assign(rhs.indices.begin(),rhs.indices.end());|' \
  include/palabos/multiGrid/coarseGridProcessors3D.hh
mpicxx -O3 -DPLB_MPI_PARALLEL -DPLB_USE_POSIX -Wno-deprecated-declarations \
  -Iinclude/palabos -Iinclude/palabos/externalLibraries -I/usr/include/eigen3 \
  permeability.cpp -o permeability -lplb
echo "build.sh: built ./permeability; run it with ./run.sh (NP=2 by default)"
