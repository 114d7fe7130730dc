# LIBERO-Goal: 10 tasks x 50 fixed initial states, 300 max steps, 10 uncounted no-op steps first,
# images turned 180 degrees (docs/method.md §9; docs/tasks.md, "LIBERO"). Needs the LIBERO extra
# (make install-libero). Episode i runs task i % 10 from initial state i // 10: 500 = the protocol.
# Demos: LIBERO's own HDF5 files (data/demo_i/obs/agentview_rgb, eye_in_hand_rgb, ...), 128 px, in
# LIBERO's download layout: the whole suite trains from its 10 files, data.folder (default
# data/libero/libero_goal)/<task name>_demo.hdf5; data.path=FILE trains on one of them.
task:
  name: libero_goal
  horizon: 300
  camera_size: 128
  cameras: [agentview, robot0_eye_in_hand]
eval:
  episodes: 500
  exec_horizon: 8
