# Held-out free-form descriptions of every test task of every benchmark, in a person's words.
# Written apart from the phrasing grammar (tgdt/tasks/phrasing.py) and never used in training:
# tests/test_phrasing.py checks that the grammar never produces one of them. They quote no return
# (scripts/free_form_eval.py gives them the templated description's target return).
cheetah_dir:
  0:
    - "Get the half-cheetah sprinting to the right, as quickly as it can manage."
    - "I'd like the cheetah robot to dash forwards along the track."
    - "Make the two-legged cheetah bolt straight ahead, full speed."
  1:
    - "Get the half-cheetah sprinting the other way, tail first, as fast as it can."
    - "I'd like the cheetah robot to dash backwards along the track."
    - "Make the cheetah scuttle in reverse, full speed."
cheetah_vel:
  2:
    - "Could you get the cheetah ambling forward, just about a quarter of a metre each second?"
    - "Slow walk please: roughly 0.2 metres every second, heading forwards."
    - "Creep ahead at something like 0.23 m per s."
  7:
    - "Could you get the cheetah trotting forward at around six tenths of a metre each second?"
    - "An easy pace, please: roughly 0.6 metres every second, heading forwards."
    - "Amble ahead at something like 2.2 kilometres an hour."
  15:
    - "Could you get the cheetah jogging forward at about 1.2 metres each second?"
    - "A moderate pace, please: roughly one and a fifth metres every second, heading forwards."
    - "Jog ahead at something like 4.3 kilometres an hour."
  23:
    - "Could you get the cheetah running forward at close to 1.8 metres each second?"
    - "A brisk pace, please: roughly one point eight metres every second, heading forwards."
    - "Run ahead at something like 6.5 kilometres an hour."
  26:
    - "Could you get the cheetah racing forward at just over 2 metres each second?"
    - "A fast pace, please: roughly two metres every second, heading forwards."
    - "Race ahead at something like 7.3 kilometres an hour."
ant_dir:
  6:
    - "Send the ant off almost due east, tilted about fifteen degrees to the north."
    - "Have the four-legged robot stroll towards bearing 15 (counting anticlockwise from the x axis)."
    - "Ant, please head a little north of east."
  17:
    - "Send the ant off almost due north, leaning ten degrees or so to the west."
    - "Have the four-legged robot stroll towards bearing 100 (counting anticlockwise from the x axis)."
    - "Ant, please head slightly west of north."
  23:
    - "Send the ant off to the north-east, a touch past halfway between east and north."
    - "Have the four-legged robot stroll towards bearing 50 (counting anticlockwise from the x axis)."
    - "Ant, please head north-east-ish."
  30:
    - "Send the ant off to the west, dipping about twenty-five degrees to the south."
    - "Have the four-legged robot stroll towards bearing 205 (counting anticlockwise from the x axis)."
    - "Ant, please head west by south-west."
  41:
    - "Send the ant off to the south-west, swinging a bit further towards the south."
    - "Have the four-legged robot stroll towards bearing 235 (counting anticlockwise from the x axis)."
    - "Ant, please head south-west, a little past it."
ml10:
  11:
    - "Grab the knob on the dial and twist it half a turn."
    - "Could the arm spin that dial round by a half revolution?"
    - "Rotate the dial on the table through 180 degrees, using the gripper."
  24:
    - "Push the handle straight down until it bottoms out."
    - "Could the arm press that lever handle downwards?"
    - "Use the gripper to force the handle down."
  41:
    - "Shove the puck over to the goal, working around the little wall in the way."
    - "Could the arm slide that puck past the barrier to the target?"
    - "Nudge the puck to its target spot even though a wall stands between them."
ml45:
  11:
    - "Grab the knob on the dial and twist it half a turn."
    - "Could the arm spin that dial round by a half revolution?"
    - "Rotate the dial on the table through 180 degrees, using the gripper."
  17:
    - "Poke the gripper down into the hole in the tabletop."
    - "Could the arm stick its hand into that opening in the table?"
    - "Lower the gripper into the hole you see on the table."
  25:
    - "Pull the sideways handle upwards."
    - "Could the arm lift that side-mounted handle up?"
    - "Raise the handle on the side of the box with the gripper."
  36:
    - "Pull the peg out of the block, sideways."
    - "Could the arm yank that peg free from its socket on the side?"
    - "Extract the peg from the hole by drawing it out to the side."
  41:
    - "Shove the puck over to the goal, working around the little wall in the way."
    - "Could the arm slide that puck past the barrier to the target?"
    - "Nudge the puck to its target spot even though a wall stands between them."
