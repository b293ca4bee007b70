"""Pictures of runs: off-screen videos (:mod:`mjcbf.viz.render`), trajectory
figures (:mod:`mjcbf.viz.plot`) and the interactive viewer
(:mod:`mjcbf.viz.viewer`). Import the submodule you need; this package
imports none of them (each pulls in MuJoCo's renderer, mediapy or matplotlib).
"""
