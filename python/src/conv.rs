//! Every conversion from simulator results to Python objects. Arrays handed to Python are
//! fresh (they own their buffer, built from a `Vec` without a copy): the caller may keep them.

use halffold_env::{CameraObs, Observation, ParticleObs, RgbImage, StepInfo, StepResult};
use numpy::ndarray::{Array1, Array2, Array3, Array4, Array5};
use numpy::IntoPyArray;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PyType};
use serde::Serialize;

/// Any serialisable value (a config, the bounds) as the Python object `json.loads` makes of its
/// JSON (floats as their shortest f32 spelling, as the config's JSON has them).
pub fn to_py<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    static LOADS: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
    let json = serde_json::to_string(value).expect("configs serialise");
    LOADS.get_or_try_init(py, || Ok::<_, PyErr>(py.import("json")?.getattr("loads")?.unbind()))?.bind(py).call1((json,))
}

/// `numpy.int64(v)`: the observation's `step`, as Gymnasium's `Discrete` samples it.
fn int64(py: Python<'_>, v: usize) -> PyResult<Bound<'_, PyAny>> {
    static INT64: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    INT64.import(py, "numpy", "int64")?.call1((v as i64,))
}

fn vec3(py: Python<'_>, v: [f32; 3]) -> Bound<'_, PyAny> {
    v.to_vec().into_pyarray(py).into_any()
}

fn labels_i8(labels: &[u8]) -> Vec<i8> {
    labels.iter().map(|&l| l as i8).collect()
}

/// One observation: the particles' dict (or their flat vector), or the camera dict.
pub fn obs_to_py(py: Python<'_>, obs: Observation, flat: bool) -> PyResult<Bound<'_, PyAny>> {
    match obs {
        Observation::Particles(p) if flat => Ok(p.flat().into_pyarray(py).into_any()),
        Observation::Particles(p) => {
            let d = PyDict::new(py);
            let n = p.labels.len();
            let labels = labels_i8(&p.labels);
            let points = Array2::from_shape_vec((n, 3), p.points.into_flattened()).expect("n x 3");
            d.set_item(intern!(py, "points"), points.into_pyarray(py))?;
            d.set_item(intern!(py, "labels"), labels.into_pyarray(py))?;
            d.set_item(intern!(py, "gripper"), vec3(py, p.gripper))?;
            d.set_item(intern!(py, "place"), vec3(py, p.place))?;
            d.set_item(intern!(py, "step"), int64(py, p.step)?)?;
            Ok(d.into_any())
        }
        Observation::Camera(c) => camera_obs_to_py(py, c),
    }
}

/// A camera observation: `points (M, 3) f32, labels (M,) i8, valid (M,) i8` in the cloud
/// modes, `depth (C, H, W) f32, rgb (C, H, W, 3) u8` in rgbd; then `gripper, place, step`.
fn camera_obs_to_py(py: Python<'_>, obs: CameraObs) -> PyResult<Bound<'_, PyAny>> {
    let d = PyDict::new(py);
    let CameraObs { camera, gripper, place, step } = obs;
    match &camera.images {
        Some(images) => {
            let c = images.len();
            let (h, w) = images.first().map_or((0, 0), |im| (im.height as usize, im.width as usize));
            let mut depth = Vec::with_capacity(c * h * w);
            let mut rgb = Vec::with_capacity(c * h * w * 3);
            for im in images {
                depth.extend_from_slice(&im.depth);
                rgb.extend_from_slice(&im.rgb);
            }
            d.set_item(
                intern!(py, "depth"),
                Array3::from_shape_vec((c, h, w), depth).expect("c x h x w").into_pyarray(py),
            )?;
            d.set_item(
                intern!(py, "rgb"),
                Array4::from_shape_vec((c, h, w, 3), rgb).expect("c x h x w x 3").into_pyarray(py),
            )?;
        }
        None => {
            let cloud = &camera.cloud;
            let m = cloud.labels.len();
            let points = Array2::from_shape_vec((m, 3), cloud.points.as_flattened().to_vec()).expect("m x 3");
            let valid: Vec<i8> = cloud.valid.iter().map(|&v| i8::from(v)).collect();
            d.set_item(intern!(py, "points"), points.into_pyarray(py))?;
            d.set_item(intern!(py, "labels"), cloud.labels.clone().into_pyarray(py))?;
            d.set_item(intern!(py, "valid"), valid.into_pyarray(py))?;
        }
    }
    d.set_item(intern!(py, "gripper"), vec3(py, gripper))?;
    d.set_item(intern!(py, "place"), vec3(py, place))?;
    d.set_item(intern!(py, "step"), int64(py, step)?)?;
    Ok(d.into_any())
}

/// The `info` dict of one env: `iou, is_success, gripper, place, hull_exit, performance,
/// normalized_performance, step, max_stretch`, then `final_iou` on the last step, `cloth` at
/// reset and `estimated_iou, points_dropped` in the camera modes.
pub fn info_to_py<'py>(py: Python<'py>, info: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let iou = f64::from(info.iou);
    d.set_item(intern!(py, "iou"), iou)?;
    d.set_item(intern!(py, "is_success"), info.is_success())?;
    d.set_item(intern!(py, "gripper"), vec3(py, info.gripper))?;
    d.set_item(intern!(py, "place"), vec3(py, info.place))?;
    d.set_item(intern!(py, "hull_exit"), info.hull_exit)?;
    d.set_item(intern!(py, "performance"), iou)?;
    d.set_item(intern!(py, "normalized_performance"), info.normalized_performance())?;
    d.set_item(intern!(py, "step"), info.step)?;
    d.set_item(intern!(py, "max_stretch"), f64::from(info.max_stretch))?;
    if let Some(f) = info.final_iou {
        d.set_item(intern!(py, "final_iou"), f64::from(f))?;
    }
    if let Some(cloth) = &info.cloth {
        d.set_item(intern!(py, "cloth"), to_py(py, cloth)?)?;
    }
    if let Some(e) = info.estimated_iou {
        d.set_item(intern!(py, "estimated_iou"), f64::from(e))?;
    }
    if let Some(n) = info.points_dropped {
        d.set_item(intern!(py, "points_dropped"), n)?;
    }
    Ok(d)
}

/// Gymnasium's `(obs, reward, terminated, truncated, info)` of one step.
pub fn step_to_py(py: Python<'_>, r: StepResult, flat: bool) -> PyResult<Bound<'_, PyAny>> {
    let info = info_to_py(py, &r.info)?;
    let obs = obs_to_py(py, r.obs, flat)?;
    (obs, f64::from(r.reward), r.terminated, false, info).into_pyobject(py).map(|t| t.into_any())
}

/// Every env's `info` dict, in order.
pub fn infos_to_py<'py>(py: Python<'py>, results: &[StepResult]) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for r in results {
        list.append(info_to_py(py, &r.info)?)?;
    }
    Ok(list)
}

/// A batch of observations, every array with a leading N.
pub fn batch_obs_to_py(py: Python<'_>, results: Vec<StepResult>, flat: bool) -> PyResult<Bound<'_, PyAny>> {
    let n = results.len();
    let mut particles: Vec<ParticleObs> = Vec::with_capacity(n);
    let mut cameras: Vec<CameraObs> = Vec::with_capacity(n);
    for r in results {
        match r.obs {
            Observation::Particles(p) => particles.push(p),
            Observation::Camera(c) => cameras.push(c),
        }
    }
    if !cameras.is_empty() {
        return batch_camera_obs_to_py(py, cameras);
    }
    if flat {
        let len = particles.first().map_or(0, |p| 4 * p.labels.len() + 7);
        let data: Vec<f32> = particles.iter().flat_map(|p| p.flat()).collect();
        return Ok(Array2::from_shape_vec((n, len), data).expect("n x len").into_pyarray(py).into_any());
    }
    let p = particles.first().map_or(0, |o| o.labels.len());
    let (mut points, mut labels) = (Vec::with_capacity(n * p * 3), Vec::with_capacity(n * p));
    let (mut gripper, mut place, mut step) =
        (Vec::with_capacity(n * 3), Vec::with_capacity(n * 3), Vec::with_capacity(n));
    for o in &particles {
        points.extend_from_slice(o.points.as_flattened());
        labels.extend(o.labels.iter().map(|&l| l as i8));
        gripper.extend_from_slice(&o.gripper);
        place.extend_from_slice(&o.place);
        step.push(o.step as i64);
    }
    let d = PyDict::new(py);
    d.set_item(intern!(py, "points"), Array3::from_shape_vec((n, p, 3), points).expect("n x p x 3").into_pyarray(py))?;
    d.set_item(intern!(py, "labels"), Array2::from_shape_vec((n, p), labels).expect("n x p").into_pyarray(py))?;
    set_common(py, &d, gripper, place, step)?;
    Ok(d.into_any())
}

fn set_common(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    gripper: Vec<f32>,
    place: Vec<f32>,
    step: Vec<i64>,
) -> PyResult<()> {
    let n = step.len();
    d.set_item(intern!(py, "gripper"), Array2::from_shape_vec((n, 3), gripper).expect("n x 3").into_pyarray(py))?;
    d.set_item(intern!(py, "place"), Array2::from_shape_vec((n, 3), place).expect("n x 3").into_pyarray(py))?;
    d.set_item(intern!(py, "step"), Array1::from_vec(step).into_pyarray(py))?;
    Ok(())
}

/// A batch of camera observations (every env of one mode and config).
fn batch_camera_obs_to_py(py: Python<'_>, batch: Vec<CameraObs>) -> PyResult<Bound<'_, PyAny>> {
    let n = batch.len();
    let d = PyDict::new(py);
    let (mut gripper, mut place, mut step) =
        (Vec::with_capacity(n * 3), Vec::with_capacity(n * 3), Vec::with_capacity(n));
    for b in &batch {
        gripper.extend_from_slice(&b.gripper);
        place.extend_from_slice(&b.place);
        step.push(b.step as i64);
    }
    if batch.first().is_some_and(|b| b.camera.images.is_some()) {
        let first = batch[0].camera.images.as_ref().and_then(|ims| ims.first());
        let (h, w) = first.map_or((0, 0), |im| (im.height as usize, im.width as usize));
        let c = batch[0].camera.images.as_ref().map_or(0, Vec::len);
        let mut depth = Vec::with_capacity(n * c * h * w);
        let mut rgb = Vec::with_capacity(n * c * h * w * 3);
        for b in &batch {
            for im in b.camera.images.iter().flatten() {
                depth.extend_from_slice(&im.depth);
                rgb.extend_from_slice(&im.rgb);
            }
        }
        d.set_item(
            intern!(py, "depth"),
            Array4::from_shape_vec((n, c, h, w), depth).expect("n x c x h x w").into_pyarray(py),
        )?;
        d.set_item(
            intern!(py, "rgb"),
            Array5::from_shape_vec((n, c, h, w, 3), rgb).expect("n x c x h x w x 3").into_pyarray(py),
        )?;
    } else {
        let m = batch.first().map_or(0, |b| b.camera.cloud.labels.len());
        let (mut points, mut labels, mut valid) =
            (Vec::with_capacity(n * m * 3), Vec::with_capacity(n * m), Vec::with_capacity(n * m));
        for b in &batch {
            points.extend_from_slice(b.camera.cloud.points.as_flattened());
            labels.extend_from_slice(&b.camera.cloud.labels);
            valid.extend(b.camera.cloud.valid.iter().map(|&v| i8::from(v)));
        }
        d.set_item(
            intern!(py, "points"),
            Array3::from_shape_vec((n, m, 3), points).expect("n x m x 3").into_pyarray(py),
        )?;
        d.set_item(intern!(py, "labels"), Array2::from_shape_vec((n, m), labels).expect("n x m").into_pyarray(py))?;
        d.set_item(intern!(py, "valid"), Array2::from_shape_vec((n, m), valid).expect("n x m").into_pyarray(py))?;
    }
    set_common(py, &d, gripper, place, step)?;
    Ok(d.into_any())
}

/// An RGB image `(H, W, 3)` u8.
pub fn rgb_image_to_py(py: Python<'_>, image: RgbImage) -> Bound<'_, PyAny> {
    let (h, w) = (image.height as usize, image.width as usize);
    Array3::from_shape_vec((h, w, 3), image.data).expect("h x w x 3").into_pyarray(py).into_any()
}
