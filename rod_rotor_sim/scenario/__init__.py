"""The scenario engine (layer 6, docs/ARCHITECTURE.md): scenario files (:mod:`.timeline`), the
one timeline player (:mod:`.engine`) and its two back-ends -- the live rig of node processes
over DDS (:mod:`.live`) and the in-process offline rig (:mod:`.offline`).
"""
