# Sourced by the bench scripts that render simulated scenes: which ground
# textures `glidepath sim` will use, said once. The real UC Merced tiles are
# not part of the repository; they are used when GLIDEPATH_SIM_TEXTURES names
# their directory, or when GLIDEPATH_DATA names the outside data folder (its
# ucmerced-runway/). Otherwise the scenes are procedural, which is not what
# the figures in docs/measurements.md were measured on.
if [[ -z ${GLIDEPATH_SIM_TEXTURES:-} && -n ${GLIDEPATH_DATA:-} ]]; then
  if [[ -d $GLIDEPATH_DATA/ucmerced-runway ]]; then
    export GLIDEPATH_SIM_TEXTURES=$GLIDEPATH_DATA/ucmerced-runway
  else
    echo "GLIDEPATH_DATA=$GLIDEPATH_DATA has no ucmerced-runway/" >&2
    exit 1
  fi
fi
if [[ -n ${GLIDEPATH_SIM_TEXTURES:-} ]]; then
  echo "sim textures: $GLIDEPATH_SIM_TEXTURES" >&2
else
  echo "sim textures: procedural (set GLIDEPATH_DATA or GLIDEPATH_SIM_TEXTURES for the real UC Merced tiles the published figures used)" >&2
fi
