# The scenarios shipped with igrip-drake. `igrip run` plays `default`;
# `igrip run --scenario_name NAME` another one. Every key not given takes the
# default of its dataclass in igrip_drake/app/scenario.py (estimator
# parameters: the *Params dataclasses of igrip_drake/estimator/).

# The scene every scenario here starts from (merged in with `<<: *scene`):
# four YCB objects of the study on the table, both hands. Its objects are
# also the default of Scenario.objects.
scene: &scene
  objects:
  - {name: 003_cracker_box, position: [-0.24, 0.18, 0.0]}
  - {name: 021_bleach_cleanser, position: [-0.08, 0.18, 0.0]}
  - {name: 006_mustard_bottle, position: [0.08, 0.18, 0.0]}
  - {name: 005_tomato_soup_can, position: [0.24, 0.18, 0.0]}
  hands: [left, right]

# The scene and a simulated session of reaches to every object with both
# grips.
default:
  <<: *scene
  source: !Simulated
    seed: 0

# One executed right-hand pinch of the mustard bottle's cap.
mustard_pinch:
  <<: *scene
  source: !Simulated
    seed: 1
    trials:
    - {hand: right, target: 006_mustard_bottle, grip: pinch, executed: true}

# `igrip device-demo`: the estimator driving a simulated assistive hand
# (models/assistive_hand.sdf) on each hand. Reaches of both grips with both
# hands, a rest, and a reach past the objects with each hand (the device must
# never close in those). Meshcat's camera faces the participant, to show the
# devices' digits (their palms face the objects).
device_demo:
  <<: *scene
  source: !Simulated
    seed: 0
    trials:
    - {hand: right, target: 006_mustard_bottle, grip: pinch}
    - {hand: left, target: 003_cracker_box, grip: palmar}
    - {hand: right, kind: rest}
    - {hand: right, target: 005_tomato_soup_can, grip: palmar}
    - {hand: left, target: 021_bleach_cleanser, grip: pinch}
    - {hand: right, kind: empty_reach}
    - {hand: left, kind: empty_reach}
    - {hand: right, target: 003_cracker_box, grip: pinch}
    - {hand: left, target: 006_mustard_bottle, grip: palmar}
  visualization:
    camera_position: [0.05, 0.6, 0.3]
    camera_target: [0.08, 0.12, 0.1]
