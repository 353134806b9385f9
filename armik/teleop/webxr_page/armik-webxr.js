// armik's WebXR page: one pose message per XR frame over a WebSocket to /pose.
//
// Messages are armik's pose schema in WebXR's reference space (+Y up, -Z forward, metres):
// {"t", "position", "orientation": {"quat_xyzw"}, "enabled", "seq", "gripper"}. armik turns them
// into its own axes (armik/teleop/webxr_frames.py); this page does no frame maths.
//
// URL options: ?hand=right|left (which controller), ?space=viewer (track the phone itself),
// ?emulate (replay a built-in pose script instead of a headset: no XR device needed),
// ?script=JSON or #script=JSON (replay these frames: [{"t", "position", "quat_xyzw", "enabled"?,
// "gripper"?}]; in the fragment, a long script never reaches the server's request line).

const params = new URLSearchParams(location.search);
const hand = params.get("hand") === "left" ? "left" : "right";
const space = params.get("space") === "viewer" ? "viewer" : "grip";
const status = document.getElementById("status");

let socket = null;
let seq = 0;
let sent = 0;

function say(text) {
  status.textContent = text;
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  socket = new WebSocket(`${scheme}://${location.host}/pose?space=${space}`);
  socket.onopen = () => say(`connected to armik (${space}, ${hand} hand)`);
  socket.onclose = (event) => {
    if (event.code === 4001) {
      say("another browser drives armik now: reload this page to take over");
      return;
    }
    say("not connected to armik: retrying…");
    setTimeout(connect, 1000);
  };
}

// The one place a message is made: the XR loop and the emulation both call it.
export function poseMessage(tSeconds, position, quatXyzw, enabled, gripper) {
  const message = {
    t: tSeconds,
    position: [position[0], position[1], position[2]],
    orientation: { quat_xyzw: [quatXyzw[0], quatXyzw[1], quatXyzw[2], quatXyzw[3]] },
    enabled: enabled,
    seq: seq++,
  };
  if (gripper !== null && gripper !== undefined) message.gripper = gripper;
  return message;
}

function send(message) {
  if (socket === null || socket.readyState !== WebSocket.OPEN) return false;
  socket.send(JSON.stringify(message));
  sent += 1;
  return true;
}

// --- a real XR session -------------------------------------------------------------------------

let selecting = false; // a pinch (hands) or a touch (phone): the dead-man switch without buttons

function inputFor(session) {
  for (const source of session.inputSources) {
    if (source.handedness === hand && source.gripSpace) return source;
  }
  return null;
}

function onFrame(time, frame, refSpace, gl) {
  const session = frame.session;
  session.requestAnimationFrame((t, f) => onFrame(t, f, refSpace, gl));
  gl.bindFramebuffer(gl.FRAMEBUFFER, session.renderState.baseLayer.framebuffer);
  gl.clearColor(0, 0, 0, 0);
  gl.clear(gl.COLOR_BUFFER_BIT);
  let pose = null;
  let enabled = selecting;
  let gripper = null;
  if (space === "viewer") {
    pose = frame.getViewerPose(refSpace);
  } else {
    const source = inputFor(session);
    if (source !== null) {
      pose = frame.getPose(source.gripSpace, refSpace);
      const buttons = source.gamepad ? source.gamepad.buttons : [];
      if (buttons.length > 1) {
        enabled = buttons[1].pressed; // squeeze: the dead-man switch
        gripper = buttons[0].value; // trigger: the gripper
      }
    }
  }
  if (!pose) return; // tracking lost: send nothing, armik's watchdog holds
  const p = pose.transform.position;
  const o = pose.transform.orientation;
  send(poseMessage(time / 1000, [p.x, p.y, p.z], [o.x, o.y, o.z, o.w], enabled, gripper));
}

async function start(mode) {
  const features = mode === "immersive-ar" ? [] : ["local-floor", "hand-tracking"];
  const session = await navigator.xr.requestSession(mode, { optionalFeatures: features });
  const canvas = document.getElementById("gl");
  const gl = canvas.getContext("webgl", { xrCompatible: true });
  await session.updateRenderState({ baseLayer: new XRWebGLLayer(session, gl) });
  let refSpace;
  try {
    refSpace = await session.requestReferenceSpace("local-floor");
  } catch {
    refSpace = await session.requestReferenceSpace("local");
  }
  session.addEventListener("selectstart", () => (selecting = true));
  session.addEventListener("selectend", () => (selecting = false));
  session.addEventListener("end", () => say("XR session ended"));
  session.requestAnimationFrame((t, f) => onFrame(t, f, refSpace, gl));
  say(`streaming the ${space === "viewer" ? "phone" : hand + " hand"} to armik`);
}

async function offerXr() {
  if (!navigator.xr) {
    say("this browser has no WebXR (it needs https, or http://localhost)");
    return;
  }
  // A controller is tracked in a headset session, the phone itself in an AR one (?space=viewer).
  const offer = space === "viewer" ? [["start-ar", "immersive-ar"]] : [["start-vr", "immersive-vr"]];
  for (const [id, mode] of offer) {
    const button = document.getElementById(id);
    button.hidden = false;
    if (await navigator.xr.isSessionSupported(mode).catch(() => false)) {
      button.disabled = false;
      button.onclick = () => start(mode).catch((err) => say(`cannot start XR: ${err}`));
    }
  }
}

// --- emulation: a pose script through the same poseMessage and socket --------------------------

const DEMO_SCRIPT = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9].map((k) => ({
  t: k * 0.05,
  position: [0.25, 1.0 + 0.01 * k, -0.3], // a hand in front of a standing operator, rising
  quat_xyzw: [0, 0, 0, 1], // the controller held hanging, thumb forward
  enabled: true,
}));

async function emulate(frames) {
  while (socket === null || socket.readyState !== WebSocket.OPEN) {
    await new Promise((resolve) => setTimeout(resolve, 20));
  }
  const started = performance.now();
  for (const frame of frames) {
    const due = started + (frame.t - frames[0].t) * 1000;
    await new Promise((resolve) => setTimeout(resolve, Math.max(0, due - performance.now())));
    const gripper = frame.gripper === undefined ? null : frame.gripper;
    const enabled = frame.enabled === undefined ? true : frame.enabled;
    send(poseMessage(frame.t, frame.position, frame.quat_xyzw, enabled, gripper));
  }
  say(`emulation done: sent ${sent} poses`);
  document.title = `armik WebXR: sent ${sent}`;
}

const fragment = new URLSearchParams(location.hash.slice(1));
const script = fragment.get("script") || params.get("script");
connect();
if (script !== null || params.has("emulate")) {
  emulate(script !== null ? JSON.parse(script) : DEMO_SCRIPT);
} else {
  offerXr();
}
