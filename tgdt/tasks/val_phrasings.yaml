# Validation phrasings: free-form descriptions of the val_tasks splits' held-out TRAINING tasks
# (Cheetah-vel [4, 12, 20, 30, 37], Ant-dir [3, 14, 27, 35, 46]), written apart from the phrasing grammar
# and from the test tasks' held-out set, for choices made on val_tasks (never for the test tasks).
cheetah_vel:
  4:
    - "Make the half-cheetah run forward at 0.375 m/s."
    - "slow jog forward, roughly 0.4 metres per second"
    - "Could you get the cheetah moving ahead at about three-eighths of a metre per second?"
    - "Go forwards at around 1.35 km/h, nice and easy."
    - "Target pace: just under 0.4 m/s, heading forward."
    - "I'd like the robot to creep forward at roughly 0.84 miles per hour."
  12:
    - "Run forward at 0.975 m/s."
    - "Can the cheetah trot ahead at just under one metre a second?"
    - "forward, ~1 m/s"
    - "Please move the half-cheetah forward at about 3.5 kilometres per hour."
    - "Keep a steady forward speed of roughly 2.2 miles per hour."
    - "What I want is a forward run at nearly a metre per second, maybe 0.98."
  20:
    - "Half-cheetah: run forward at 1.575 m/s."
    - "Get it going forwards at about one and a half metres per second, perhaps a touch more."
    - "forward at ~1.6 m/s please"
    - "Could you run the robot ahead at around 5.7 km/h?"
    - "Hold a forward pace of roughly three and a half miles per hour."
    - "I need the cheetah moving forward a little faster than 1.5 metres each second."
  30:
    - "Run the half-cheetah forward at 2.325 m/s."
    - "forward, roughly 2.3 m/s"
    - "Can you have it run ahead at about 8.4 km/h?"
    - "Go forwards at just about five miles an hour."
    - "I'd like a forward run a bit above two and a quarter metres per second."
    - "Make the robot move forward at a little over 2.3 metres a second, steadily."
  37:
    - "Have the half-cheetah run forward at 2.85 m/s."
    - "Push it forward hard, close to 2.9 metres per second."
    - "fast forward run, around 10.3 km/h"
    - "Could the cheetah go forward at roughly 6.4 miles per hour?"
    - "target: forward, just under 2.9 m/s"
    - "Run ahead at two point eight five metres a second, as steadily as you can."
ant_dir:
  3:
    - "Walk the ant towards 236 degrees, anticlockwise from the x axis."
    - "Head south-west, drifting slightly more towards the south."
    - "ant: go SW-ish, about 235°"
    - "Could the ant walk on a compass bearing of roughly 214 degrees?"
    - "Make the robot travel toward seven o'clock, with twelve being north."
    - "Move in the direction of about 4.1 radians from east."
  14:
    - "Walk the ant in the direction of 199 degrees."
    - "Head a little south of due west."
    - "west, tilted about 20° toward south"
    - "Can the four-legged robot go roughly west-south-west?"
    - "Please walk on a compass bearing of about 250 degrees."
    - "direction ≈ 3.47 rad, counter-clockwise from +x"
  27:
    - "Send the ant walking at 105 degrees from the x axis."
    - "Go north, veering slightly toward the west."
    - "ant heading: roughly north by west"
    - "Could you walk it toward about half past eleven on a clock face, north at twelve?"
    - "Walk on a compass bearing near 345°."
    - "I want the robot to head about 15 degrees west of north."
  35:
    - "Have the ant walk at 43 degrees anticlockwise from east."
    - "Head north-east."
    - "NE, ~45°"
    - "Can the ant move diagonally between east and north, leaning very slightly toward east?"
    - "Walk on a bearing of about 47 degrees, please."
    - "Direction: roughly 0.74 radians counter-clockwise from the +x axis."
  46:
    - "Walk the ant toward 280 degrees."
    - "Go south, bearing just a touch east."
    - "heading: 80 degrees clockwise from the x axis, so minus 80"
    - "Could the robot walk on a compass bearing of about 170°?"
    - "Head toward half past five on a clock face where twelve is north."
    - "I'd like it to travel roughly 10 degrees east of due south."
