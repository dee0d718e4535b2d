ignored:
  # Debian's stable archive keeps one libllvm19 per point release; a pinned version would
  # stop resolving at the next one, breaking the build.
  - DL3008
