"""Offline build tools: they write the committed arm descriptions and the object library.

The runtime (the arms, the tasks, the object catalog) never imports this package; a test checks
that ``import maniskill_hybrid`` loads none of it. The tools import the runtime for the values
they write (the arms' datasheet limits, the cup, the catalog's size bounds). Each one runs as a
module:

    python -m maniskill_hybrid.tools.build_descriptions   # KUKA, Panda, Kinova (+ the UR5e cache file)
    python -m maniskill_hybrid.tools.build_uf850_urdf     # UF850
    python -m maniskill_hybrid.tools.render_home          # docs/robots.png
    python -m maniskill_hybrid.tools.build                # the object library (the [assets] extra)
    python -m maniskill_hybrid.tools.sheet                # only the library's contact sheets
"""
