"""Matplotlib figures of scenes, designs, renders and the wave study.

* :mod:`.scene_figures` — scene previews and feasibility checks
* :mod:`.design_figures` — target, layer maps and centre-line profiles (Fig. 3)
* :mod:`.render_figures` — images, lightfield overlays and animations
* :mod:`.global_figures` — the global design (Algorithm 1 and its refinement) seen from the extreme views (Fig. 9)
* :mod:`.wave_figures` — the geometric-vs-wave study (Fig. 17) and the chromatic lobes of wrapping
* :mod:`.slm_figures` — the labelled Nyquist figure of a design's SLM frames (``passive3d figure nyquist``)
* :mod:`.presenters` — each experiment's figure and caption for the report
"""
