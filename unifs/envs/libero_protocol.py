"""The LIBERO evaluation protocol (docs/method.md §9, as OpenVLA and VLA-Adapter run it).

Each suite has 10 tasks x 50 fixed initial states. Evaluation episode i runs task i % 10 from its
initial state i // 10: 500 episodes cover every (task, initial state) pair once, and the first
10 k episodes give every task the same k initial states (eval.episodes=50 -> 5 per task);
past 500 the pairs repeat (with other seeds: LIBERO places its fixtures anew at every reset).
Each episode starts with 10 no-op steps (objects settle; not counted in the step budget), and
the camera images are turned 180 degrees from MuJoCo's render. Max steps per suite are
task.horizon in experiments/task/libero_*.yaml: 220 / 280 / 300 / 520.

Needs no simulator (unifs.envs.protocol groups episodes by task with it), and neither does the
table of the suites' tasks, in LIBERO's standard order, with their instructions: training maps a
suite's demo files (`<task name>_demo.hdf5`) to its tasks without importing LIBERO, and LiberoEnv
checks the table against LIBERO's benchmark when it makes a task's env.
"""
from __future__ import annotations

import numpy as np

TASKS_PER_SUITE = 10
INIT_STATES_PER_TASK = 50
WAIT_STEPS = 10
NOOP_ACTION = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0])  # no motion, gripper open
DEMO_SUFFIX = "_demo.hdf5"  # LIBERO's demo files: <task name>_demo.hdf5, one per task

SUITE_TASKS: dict[str, tuple[tuple[str, str], ...]] = {
    "libero_spatial": (
        ("pick_up_the_black_bowl_between_the_plate_and_the_ramekin_and_place_it_on_the_plate",
         "pick up the black bowl between the plate and the ramekin and place it on the plate"),
        ("pick_up_the_black_bowl_next_to_the_ramekin_and_place_it_on_the_plate",
         "pick up the black bowl next to the ramekin and place it on the plate"),
        ("pick_up_the_black_bowl_from_table_center_and_place_it_on_the_plate",
         "pick up the black bowl from table center and place it on the plate"),
        ("pick_up_the_black_bowl_on_the_cookie_box_and_place_it_on_the_plate",
         "pick up the black bowl on the cookie box and place it on the plate"),
        ("pick_up_the_black_bowl_in_the_top_drawer_of_the_wooden_cabinet_and_place_it_on_the_plate",
         "pick up the black bowl in the top drawer of the wooden cabinet and place it on the plate"),
        ("pick_up_the_black_bowl_on_the_ramekin_and_place_it_on_the_plate",
         "pick up the black bowl on the ramekin and place it on the plate"),
        ("pick_up_the_black_bowl_next_to_the_cookie_box_and_place_it_on_the_plate",
         "pick up the black bowl next to the cookie box and place it on the plate"),
        ("pick_up_the_black_bowl_on_the_stove_and_place_it_on_the_plate",
         "pick up the black bowl on the stove and place it on the plate"),
        ("pick_up_the_black_bowl_next_to_the_plate_and_place_it_on_the_plate",
         "pick up the black bowl next to the plate and place it on the plate"),
        ("pick_up_the_black_bowl_on_the_wooden_cabinet_and_place_it_on_the_plate",
         "pick up the black bowl on the wooden cabinet and place it on the plate"),
    ),
    "libero_object": (
        ("pick_up_the_alphabet_soup_and_place_it_in_the_basket",
         "pick up the alphabet soup and place it in the basket"),
        ("pick_up_the_cream_cheese_and_place_it_in_the_basket",
         "pick up the cream cheese and place it in the basket"),
        ("pick_up_the_salad_dressing_and_place_it_in_the_basket",
         "pick up the salad dressing and place it in the basket"),
        ("pick_up_the_bbq_sauce_and_place_it_in_the_basket",
         "pick up the bbq sauce and place it in the basket"),
        ("pick_up_the_ketchup_and_place_it_in_the_basket",
         "pick up the ketchup and place it in the basket"),
        ("pick_up_the_tomato_sauce_and_place_it_in_the_basket",
         "pick up the tomato sauce and place it in the basket"),
        ("pick_up_the_butter_and_place_it_in_the_basket",
         "pick up the butter and place it in the basket"),
        ("pick_up_the_milk_and_place_it_in_the_basket",
         "pick up the milk and place it in the basket"),
        ("pick_up_the_chocolate_pudding_and_place_it_in_the_basket",
         "pick up the chocolate pudding and place it in the basket"),
        ("pick_up_the_orange_juice_and_place_it_in_the_basket",
         "pick up the orange juice and place it in the basket"),
    ),
    "libero_goal": (
        ("open_the_middle_drawer_of_the_cabinet",
         "open the middle drawer of the cabinet"),
        ("put_the_bowl_on_the_stove",
         "put the bowl on the stove"),
        ("put_the_wine_bottle_on_top_of_the_cabinet",
         "put the wine bottle on top of the cabinet"),
        ("open_the_top_drawer_and_put_the_bowl_inside",
         "open the top drawer and put the bowl inside"),
        ("put_the_bowl_on_top_of_the_cabinet",
         "put the bowl on top of the cabinet"),
        ("push_the_plate_to_the_front_of_the_stove",
         "push the plate to the front of the stove"),
        ("put_the_cream_cheese_in_the_bowl",
         "put the cream cheese in the bowl"),
        ("turn_on_the_stove",
         "turn on the stove"),
        ("put_the_bowl_on_the_plate",
         "put the bowl on the plate"),
        ("put_the_wine_bottle_on_the_rack",
         "put the wine bottle on the rack"),
    ),
    "libero_10": (
        ("LIVING_ROOM_SCENE2_put_both_the_alphabet_soup_and_the_tomato_sauce_in_the_basket",
         "put both the alphabet soup and the tomato sauce in the basket"),
        ("LIVING_ROOM_SCENE2_put_both_the_cream_cheese_box_and_the_butter_in_the_basket",
         "put both the cream cheese box and the butter in the basket"),
        ("KITCHEN_SCENE3_turn_on_the_stove_and_put_the_moka_pot_on_it",
         "turn on the stove and put the moka pot on it"),
        ("KITCHEN_SCENE4_put_the_black_bowl_in_the_bottom_drawer_of_the_cabinet_and_close_it",
         "put the black bowl in the bottom drawer of the cabinet and close it"),
        ("LIVING_ROOM_SCENE5_put_the_white_mug_on_the_left_plate_and_put_the_yellow_and_white_mug_on_the_right_plate",
         "put the white mug on the left plate and put the yellow and white mug on the right plate"),
        ("STUDY_SCENE1_pick_up_the_book_and_place_it_in_the_back_compartment_of_the_caddy",
         "pick up the book and place it in the back compartment of the caddy"),
        ("LIVING_ROOM_SCENE6_put_the_white_mug_on_the_plate_and_put_the_chocolate_pudding_to_the_right_of_the_plate",
         "put the white mug on the plate and put the chocolate pudding to the right of the plate"),
        ("LIVING_ROOM_SCENE1_put_both_the_alphabet_soup_and_the_cream_cheese_box_in_the_basket",
         "put both the alphabet soup and the cream cheese box in the basket"),
        ("KITCHEN_SCENE8_put_both_moka_pots_on_the_stove",
         "put both moka pots on the stove"),
        ("KITCHEN_SCENE6_put_the_yellow_and_white_mug_in_the_microwave_and_close_it",
         "put the yellow and white mug in the microwave and close it"),
    ),
}


def episode_slot(index: int) -> tuple[int, int]:
    """(task within the suite, initial state) of evaluation episode `index`."""
    if index < 0:
        raise ValueError(f"episode index must be >= 0, got {index}")
    task, init_state = index % TASKS_PER_SUITE, (index // TASKS_PER_SUITE) % INIT_STATES_PER_TASK
    return task, init_state


def turn_180(image: np.ndarray) -> np.ndarray:
    """A MuJoCo render (rows bottom-up) turned 180 degrees, as the LIBERO protocol feeds the policy."""
    return np.ascontiguousarray(image[::-1, ::-1])


def protocol_summary() -> dict:
    """What eval.json records of the protocol."""
    return {"tasks_per_suite": TASKS_PER_SUITE, "init_states_per_task": INIT_STATES_PER_TASK,
            "episode_slot": "task = i % 10, init_state = (i // 10) % 50, seed = eval.seed + i", "wait_steps": WAIT_STEPS,
            "wait_action": NOOP_ACTION.tolist(), "image_turn_degrees": 180}
