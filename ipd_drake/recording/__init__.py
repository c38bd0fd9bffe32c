"""Recording demonstrations in the browser: a person drives a domain's robot in Meshcat.

* :mod:`~ipd_drake.recording.driver`: the :class:`~.driver.RecordingDriver` protocol a domain
  implements (its scene, its keys, one motion step, whether a step is refused and why).
* :mod:`~ipd_drake.recording.controls`: the Meshcat GUI buttons; keys are buttons with a key
  code, and the labels of some buttons show the recorder's state.
* :mod:`~ipd_drake.recording.gamepad`: a gamepad's buttons and sticks mapped onto the same
  commands as the keys.
* :mod:`~ipd_drake.recording.arm_teleop`: an arm's hand driven by key presses (twists through
  Drake's differential IK, joint limits, colliding steps refused), for every Sawyer domain.
* :mod:`~ipd_drake.recording.files`: where a take is written, atomically and never over an
  existing file.
* :mod:`~ipd_drake.recording.session`: the recorder itself: the tick loop at the recording
  rate, start / stop / save / discard, constraint annotations, browser connections.

The layer sits above :mod:`ipd_drake.viz` and below the domains: each domain's
``recorder.py`` implements a driver and its ``cli.py`` adds ``ipd-drake record <domain>``.
Meshcat must be used from the thread that created it, and destroying it can block (see
:mod:`~ipd_drake.recording.session`); nothing here starts a thread.
"""
