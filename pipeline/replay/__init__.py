"""Replays of recorded robot runs, computed (the files are read by :mod:`pipeline.io`).

A recorded run (:mod:`.log`) and a floor map (:mod:`.groundmap`) in, frozen results out
(:func:`pipeline.replay.run.replay`): detections from the ground-sensor traces
(:mod:`.detections`), the map registered to the truth (:mod:`.registration`), each estimator
over the run (:mod:`.estimator`, its inputs and outputs :mod:`.estimator_records`,
associating detections with :mod:`.association`, recovering with :mod:`.recovery`), judged
against the motion-capture truth (:mod:`.scoring`, :mod:`.analysis`,
:mod:`.recovery_judging`) and tabulated (:mod:`.summary_tables`, :mod:`.trajectory_tables`,
:mod:`.detection_tables`, :mod:`.recovery_tables`, :mod:`.registration_tables`, :mod:`.tum`).
What a dataset file says is :mod:`.dataset_spec`, its estimators' entries :mod:`.estimator_spec`.
"""
