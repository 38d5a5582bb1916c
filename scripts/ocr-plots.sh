#!/usr/bin/env bash
# scripts/ocr-plots.sh DIR: every PNG under DIR read by an OCR engine (Tesseract: Debian's
# tesseract-ocr), its words printed; fails if one picture gives no word of three letters or more,
# the check that a picture reads on its own.
set -euo pipefail
dir=${1:?usage: scripts/ocr-plots.sh DIR}
command -v tesseract >/dev/null || { echo "ocr-plots: needs tesseract (apt-get install tesseract-ocr)" >&2; exit 2; }
blind=0
while IFS= read -r -d '' png; do
  words=$(tesseract "$png" - 2>/dev/null | tr -s '[:space:]' ' ')
  count=$(grep -oE '[[:alpha:]]{3,}' <<<"$words" | wc -l || true)
  printf '%4d words  %s: %.120s\n' "$count" "$png" "$words"
  ((count > 0)) || blind=$((blind + 1))
done < <(find "$dir" -name '*.png' -print0 | sort -z)
if ((blind)); then
  echo "ocr-plots: $blind picture(s) with no word" >&2
  exit 1
fi
