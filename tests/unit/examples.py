"""Small hand-made documents in each file format, used by the schema and reader tests."""

import numpy as np

IDENTITY = np.eye(4).tolist()


def grasp_library_object(object_id="cube_40mm"):
    T = np.eye(4)
    T[2, 3] = 0.0
    return {
        "format": "bingrasp.grasp_library_object",
        "version": "1.0",
        "object_id": object_id,
        "name": "Cube 40 mm",
        "mesh": {
            "path": f"meshes/{object_id}.obj",
            "sha256": "0" * 64,
            "unit": "m",
            "scale_to_m": 1.0,
            "extents_m": [0.04, 0.04, 0.04],
            "volume_m3": 6.4e-5,
            "watertight": True,
            "repairs": [],
        },
        "gripper": {"name": "franka_panda", "stroke_m": 0.08, "finger_width_m": 0.02, "force_continuous_n": 70.0, "force_peak_n": 140.0},
        "skeleton": {"method": "contraction", "points": [[0.0, 0.0, 0.0]], "centres": [[0.0, 0.0, 0.0]]},
        "parameters": {"mass_kg": [0.05, 0.2], "force_n": [2.0, 70.0], "lateral_friction": [0.2, 1.0], "spinning_friction": [0.0, 0.01]},
        "seed": 7,
        "grasps": [
            {
                "grasp_id": f"{object_id}-g0000",
                "centre_index": 0,
                "approach": {"azimuth_rad": 0.0, "elevation_rad": 1.5707963, "roll_rad": 0.0},
                "T_obj_grasp": T.tolist(),
                "width_m": 0.04,
                "contacts": [
                    {"point": [0.0, -0.02, 0.0], "normal": [0.0, -1.0, 0.0]},
                    {"point": [0.0, 0.02, 0.0], "normal": [0.0, 1.0, 0.0]},
                ],
                "trials": [
                    {
                        "success": True,
                        "mass_kg": 0.1,
                        "force_n": 30.0,
                        "lateral_friction": 0.5,
                        "spinning_friction": 0.001,
                        "pose_error": [0, 0, 0, 0, 0, 0],
                        "failure": None,
                    }
                ],
                "stats": {"n_trials": 1, "n_success": 1, "success_rate": 1.0, "wilson_low": 0.2065, "wilson_high": 1.0, "confidence": 0.95},
                "quality": 0.8,
            }
        ],
    }


def grasp_library_index(object_id="cube_40mm"):
    return {
        "format": "bingrasp.grasp_library_index",
        "version": "1.0",
        "objects": [
            {
                "object_id": object_id,
                "name": "Cube 40 mm",
                "file": f"objects/{object_id}.json",
                "num_grasps": 1,
                "mean_quality": 0.8,
                "mesh_sha256": "0" * 64,
            }
        ],
        "failed": [],
    }


def scene_annotation():
    K = [[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]]
    T_cam_obj = np.eye(4)
    T_cam_obj[2, 3] = 0.8
    return {
        "format": "bingrasp.scene_annotation",
        "version": "1.0",
        "scene_id": "scene_000000",
        "scene_index": 0,
        "seed": 1,
        "scene_seed": 12345,
        "versions": {"bingrasp": "0.1.0", "blender": "5.0.1"},
        "files": {
            "rgb": "rgb.png",
            "depth": "depth.npy",
            "depth_png": "depth_mm.png",
            "sensor_depth": {"kinect_v1": "depth_kinect_v1.npy"},
            "depth_png_scale_m": 0.001,
            "instance_mask": "instances.png",
            "class_mask": "classes.png",
        },
        "camera": {"K": K, "width": 640, "height": 480, "T_world_cam": IDENTITY, "preset": None},
        "fill": {
            "objects": 1,
            "volume_fraction": 0.0012,
            "height_fraction": 0.25,
            "packaging_volume_fraction": 0.0,
            "object_volume_m3": 6.4e-5,
            "inner_volume_m3": 0.0533,
            "target_volume_fraction": 0.1,
        },
        "classes": [
            {"id": 0, "name": "background"},
            {"id": 1, "name": "carrier"},
            {"id": 2, "name": "packaging"},
            {"id": 3, "name": "cube_40mm"},
        ],
        "instances": [
            {
                "instance_id": 1,
                "object_id": "cube_40mm",
                "category": "object",
                "class_id": 3,
                "T_cam_obj": T_cam_obj.tolist(),
                "bbox": [300, 220, 40, 40],
                "visible_pixels": 1600,
                "visible_fraction": 1.0,
            }
        ],
        "grasps": [
            {
                "instance_id": 1,
                "object_id": "cube_40mm",
                "grasp_id": "cube_40mm-g0000",
                "T_cam_grasp": T_cam_obj.tolist(),
                "width_m": 0.04,
                "quality": 0.8,
                "success_rate": 1.0,
                "success_interval": [0.2065, 1.0],
                "reachable": True,
                "reason": None,
                "blocker_instance_id": None,
                "rect": {"center_px": [320.0, 240.0], "angle_rad": 1.5707963, "width_px": 30.0, "jaw_px": 15.0},
            }
        ],
    }
