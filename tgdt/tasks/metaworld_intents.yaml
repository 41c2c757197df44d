# What each Meta-World (v3) task asks of the robot, in words: the [task_intent] of a description.
# Keyed by Meta-World's task name; every MT50 name must be here (tests/test_descriptions.py checks).
assembly-v3: picking up a nut and placing it onto a peg
basketball-v3: dunking a basketball into the hoop
bin-picking-v3: grasping a puck from one bin and placing it into the other bin
box-close-v3: grasping the lid and closing the box with it
button-press-topdown-v3: pressing a button from the top
button-press-topdown-wall-v3: pressing a button from the top with a short wall in front of it
button-press-v3: pressing a button from the front
button-press-wall-v3: pressing a button from the front with a short wall in front of it
coffee-button-v3: pressing the button on a coffee machine
coffee-pull-v3: pulling a mug out from under a coffee machine
coffee-push-v3: pushing a mug under a coffee machine
dial-turn-v3: rotating a dial by 180 degrees
disassemble-v3: picking a nut off a peg
door-close-v3: closing a door that swings on a revolving joint
door-lock-v3: locking a door by rotating its lock clockwise
door-open-v3: opening a door that swings on a revolving joint
door-unlock-v3: unlocking a door by rotating its lock counter-clockwise
hand-insert-v3: inserting the gripper into a hole in the table
drawer-close-v3: pushing a drawer closed
drawer-open-v3: opening a drawer
faucet-open-v3: rotating a faucet handle counter-clockwise to open it
faucet-close-v3: rotating a faucet handle clockwise to close it
hammer-v3: hammering a nail into the wall with a hammer
handle-press-side-v3: pressing a handle down from the side
handle-press-v3: pressing a handle down
handle-pull-side-v3: pulling a handle up from the side
handle-pull-v3: pulling a handle up
lever-pull-v3: pulling a lever up
pick-place-wall-v3: picking up a puck and placing it at a goal behind a wall
pick-out-of-hole-v3: picking a puck up out of a hole
pick-place-v3: picking up a puck and placing it at a goal position
plate-slide-v3: sliding a plate into a cabinet
plate-slide-side-v3: sliding a plate into a cabinet from the side
plate-slide-back-v3: sliding a plate out of a cabinet
plate-slide-back-side-v3: sliding a plate out of a cabinet to the side
peg-insert-side-v3: inserting a peg into a hole from the side
peg-unplug-side-v3: unplugging a peg from a hole to the side
soccer-v3: kicking a soccer ball into the goal
stick-push-v3: grasping a stick and pushing a box with it
stick-pull-v3: grasping a stick and pulling a box with it
push-v3: pushing a puck to a goal position
push-wall-v3: pushing a puck to a goal position around a short wall
push-back-v3: pulling a puck back to a goal position
reach-v3: reaching a goal position with the gripper
reach-wall-v3: reaching a goal position with the gripper over a short wall
shelf-place-v3: picking up a puck and placing it onto a shelf
sweep-into-v3: sweeping a puck into a hole
sweep-v3: sweeping a puck off the table
window-open-v3: sliding a window open
window-close-v3: sliding a window closed
