# SPDX-License-Identifier: Apache-2.0
"""
The use-cases of vibtx, one module each: typed inputs in, typed results out.

A job is what a command or a node does, written once: it takes paths, a loaded model,
settings dataclasses and flags, writes into the work folder it is given (the path of
the caller's :class:`~vibtx_ros.files.outputs.SafeOutput`: the caller keeps the output's
check, lock, commit and interrupt handling) and returns a small frozen dataclass
(``to_dict()`` only where it is written as JSON). A job never prints, parses
arguments or touches ROS: progress, when it has any, goes to a callback argument.

* :mod:`~vibtx_ros.jobs.bag_prediction` - predict a bag: its copy with the predicted
  seat acceleration (``vibtx predict``, the main job);
* :mod:`~vibtx_ros.jobs.bag_analysis` - analyse one bag into a report folder, its
  likely causes estimated before anything is written (``vibtx analyze`` of one bag,
  the transmissibility_analyzer's bag mode, the main job);
* :mod:`~vibtx_ros.jobs.fleet_analysis` - analyse many bags, a folder each, and the
  fleet summary (``vibtx analyze`` of several bags);
* :mod:`~vibtx_ros.jobs.main_job` - ``vibtx report``: model, sample bag, predictor,
  analysis, report folder and ``summary.json``;
* :mod:`~vibtx_ros.jobs.model_update` - ``vibtx update``: fit physical parameters to
  bags, the updated config written;
* :mod:`~vibtx_ros.jobs.whatif_replay` - ``vibtx whatif``: a drive replayed through
  other configurations;
* :mod:`~vibtx_ros.jobs.receptance_export` - ``vibtx export-uff``: a substructure's
  receptance as UFF 58;
* :mod:`~vibtx_ros.jobs.field_simulation` - ``vibtx simulate``: a field test as a bag;
* :mod:`~vibtx_ros.jobs.natural_modes` and :mod:`~vibtx_ros.jobs.dof_listing` -
  ``vibtx modes`` and ``vibtx dofs``.

Who may import it: :mod:`vibtx_ros.commands` and :mod:`vibtx_ros.nodes` (the
adapters: they parse, call a job, format and choose the exit code). A job imports the
layers below (analysis, report, updating, dynamics, bagio, predictor, outputs' helpers),
never rclpy, argparse, a command or a node (test/foundation/test_import_graph.py).
"""
