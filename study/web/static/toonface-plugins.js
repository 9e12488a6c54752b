/*
 * toonface online experiment: the jsPsych 8 plugins of the clip, the rating scale and the
 * playback check (toonface project code; the lab versions are study/player.py and study/screens.py).
 *
 * FrameWatch logs what the lab's frame player logs: for every clip frame that reached the
 * screen, its number and the unix time it was displayed (requestVideoFrameCallback's
 * mediaTime and expectedDisplayTime), and how many clip frames were skipped before it;
 * a clip frame never displayed counts as dropped.  It also samples the picture (a 16x12
 * canvas copy of the frame) to tell a playing video from a black one.
 */
(function () {
  "use strict";
  const PT = jsPsychModule.ParameterType;
  const BLACK = 8; // mean luma (0..255) at or below which a frame counts as black

  function unixSeconds(perfMs) {
    return Math.round((performance.timeOrigin + perfMs) * 1000) / 1e6;
  }

  function esc(text) {
    const map = { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" };
    return String(text).replace(/[&<>"']/g, (c) => map[c]);
  }

  function para(text) {
    return esc(text).replace(/\n/g, "<br>");
  }

  class FrameWatch {
    constructor(video, fps) {
      this.video = video;
      this.fps = fps;
      this.flips = []; // [clip_frame, unix display time, clip frames skipped before it]
      this.last = -1;
      this.maxLuma = 0;
      this.sampleErrors = 0;
      this.stopped = false;
      this.canvas = document.createElement("canvas");
      this.canvas.width = 16;
      this.canvas.height = 12;
      this.ctx = this.canvas.getContext("2d", { willReadFrequently: true });
      this.rvfc = typeof video.requestVideoFrameCallback === "function";
      if (this.rvfc) {
        const onFrame = (now, meta) => {
          if (this.stopped) return;
          this.frame(meta.mediaTime, meta.expectedDisplayTime);
          this.handle = video.requestVideoFrameCallback(onFrame);
        };
        this.handle = video.requestVideoFrameCallback(onFrame);
      } else {
        // no requestVideoFrameCallback: the media time at each animation frame
        const step = (now) => {
          if (this.stopped) return;
          if (!video.paused && video.readyState >= 2) this.frame(video.currentTime, now);
          this.handle = requestAnimationFrame(step);
        };
        this.handle = requestAnimationFrame(step);
      }
    }

    frame(mediaTime, displayTime) {
      const f = Math.round(mediaTime * this.fps);
      if (f <= this.last) return;
      this.flips.push([f, unixSeconds(displayTime), f - this.last - 1]);
      this.last = f;
      this.sample();
    }

    sample() {
      try {
        this.ctx.drawImage(this.video, 0, 0, this.canvas.width, this.canvas.height);
        const px = this.ctx.getImageData(0, 0, this.canvas.width, this.canvas.height).data;
        let sum = 0;
        for (let i = 0; i < px.length; i += 4) sum += 0.2126 * px[i] + 0.7152 * px[i + 1] + 0.0722 * px[i + 2];
        this.maxLuma = Math.max(this.maxLuma, sum / (px.length / 4));
      } catch (err) {
        this.sampleErrors += 1;
      }
    }

    stop() {
      this.stopped = true;
      if (this.rvfc && this.handle !== undefined && this.video.cancelVideoFrameCallback) {
        this.video.cancelVideoFrameCallback(this.handle);
      } else if (this.handle !== undefined) {
        cancelAnimationFrame(this.handle);
      }
    }

    /** The playback log of a clip of `frames` frames: every frame is either shown or dropped. */
    result(frames) {
      const flips = this.flips.filter((f) => f[0] < frames);
      const times = flips.map((f) => f[1]);
      const advancing = flips.length >= 2 && times.every((t, i) => i === 0 || t >= times[i - 1]) &&
        times[times.length - 1] > times[0];
      return {
        flips: flips,
        shown: flips.length,
        dropped: Math.max(0, frames - flips.length),
        bright: this.maxLuma > BLACK,
        max_luma: Math.round(this.maxLuma * 10) / 10,
        advancing: advancing,
        rvfc: this.rvfc,
      };
    }
  }

  /** Plays one clip in a fresh <video>; calls done(result) once. */
  function playClip(jsPsych, box, clip, opts, done) {
    const video = document.createElement("video");
    video.className = "tf-clip";
    video.playsInline = true;
    video.muted = !opts.audio;
    video.volume = opts.volume;
    video.preload = "auto";
    video.disablePictureInPicture = true;
    video.style.height = opts.height;
    video.src = jsPsych.pluginAPI.getVideoBuffer(clip.src) || clip.src;
    box.appendChild(video);
    const watch = new FrameWatch(video, clip.fps);
    let finished = false;
    let guard = null;
    const arm = () => {
      clearTimeout(guard);
      guard = setTimeout(() => finish("stalled"), (clip.frames / clip.fps) * 1000 + 10000);
    };
    const finish = (why) => {
      if (finished) return;
      finished = true;
      clearTimeout(guard);
      watch.stop();
      video.pause();
      const result = watch.result(clip.frames);
      result.ended = why;
      video.removeAttribute("src");
      video.load();
      done(result);
    };
    video.addEventListener("ended", () => finish("ended"));
    video.addEventListener("error", () => finish("error"));
    const start = () => {
      arm();
      video.play().catch((err) => {
        if (err && err.name === "NotAllowedError") {
          // sound needs a click or key press on the page first (after a reload, say)
          clearTimeout(guard);
          const button = document.createElement("button");
          button.className = "jspsych-btn tf-play";
          button.textContent = opts.texts.click_to_play;
          button.addEventListener("click", () => {
            button.remove();
            start();
          });
          box.appendChild(button);
        } else {
          finish("error");
        }
      });
    };
    start();
    return video;
  }

  class ClipPlugin {
    constructor(jsPsych) {
      this.jsPsych = jsPsych;
    }

    trial(display, trial) {
      let attempts = 0;
      const run = () => {
        attempts += 1;
        display.innerHTML = '<div class="tf-fixation">+</div>';
        this.jsPsych.pluginAPI.setTimeout(() => {
          display.innerHTML = "";
          const box = document.createElement("div");
          box.className = "tf-stage";
          display.appendChild(box);
          const opts = {
            audio: trial.audio,
            volume: trial.volume,
            height: `${trial.clip_height * 100}vh`,
            texts: trial.texts,
          };
          playClip(this.jsPsych, box, trial.clip, opts, (result) => {
            result.attempts = attempts;
            result.audio = trial.audio;
            if ((result.shown === 0 || !result.bright) && attempts < trial.max_attempts) {
              display.innerHTML = `<div class="tf-message">${para(trial.texts.replay)}</div>`;
              this.jsPsych.pluginAPI.getKeyboardResponse({
                callback_function: run,
                valid_responses: [" "],
                persist: false,
                allow_held_key: false,
              });
              return;
            }
            // still no picture after the replays: no frame reached the screen as decoded
            if (result.shown === 0 || !result.bright) result.dropped = trial.clip.frames;
            display.innerHTML = "";
            this.jsPsych.finishTrial(result);
          });
        }, trial.fixation * 1000);
      };
      run();
    }
  }
  ClipPlugin.info = {
    name: "toonface-clip",
    version: "1.0.0",
    parameters: {
      clip: { type: PT.OBJECT, default: null }, // {src, frames, fps, width, height}
      audio: { type: PT.BOOL, default: false },
      volume: { type: PT.FLOAT, default: 1.0 },
      fixation: { type: PT.FLOAT, default: 0.5 }, // seconds of fixation cross
      clip_height: { type: PT.FLOAT, default: 0.7 }, // fraction of the window height
      max_attempts: { type: PT.INT, default: 3 },
      texts: { type: PT.OBJECT, default: {} },
    },
    data: {},
  };

  class RatingPlugin {
    constructor(jsPsych) {
      this.jsPsych = jsPsych;
    }

    trial(display, trial) {
      const n = trial.points;
      const q = trial.question;
      let buttons = "";
      for (let i = 1; i <= n; i++) {
        buttons += `<button type="button" class="tf-point" data-rating="${i}">${i}</button>`;
      }
      display.innerHTML =
        `<div class="tf-rating"><p class="tf-question">${para(q.text)}</p>` +
        `<div class="tf-scale">${buttons}</div>` +
        `<div class="tf-anchors"><span>1 = ${esc(q.low)}</span><span>${n} = ${esc(q.high)}</span></div>` +
        `<p class="tf-prompt">${esc(trial.prompt)}</p></div>`;
      let onset = performance.now();
      requestAnimationFrame((ts) => {
        onset = ts; // the frame the scale is painted in
      });
      let done = false;
      const answer = (rating, when, via) => {
        if (done) return;
        done = true;
        document.removeEventListener("keydown", onKey);
        display.innerHTML = "";
        this.jsPsych.finishTrial({
          rating: rating,
          onset: unixSeconds(onset),
          response_time: unixSeconds(when),
          rt: Math.round(Math.max(0, when - onset) * 1000) / 1e6,
          via: via,
        });
      };
      const onKey = (e) => {
        if (e.repeat) return;
        let r = null;
        if (/^[1-9]$/.test(e.key)) r = Number(e.key);
        const pad = /^Numpad([1-9])$/.exec(e.code);
        if (r === null && pad) r = Number(pad[1]);
        if (r !== null && r <= n) {
          e.preventDefault();
          answer(r, e.timeStamp, "key");
        }
      };
      document.addEventListener("keydown", onKey);
      display.querySelectorAll(".tf-point").forEach((b) => {
        b.addEventListener("click", (e) => answer(Number(b.dataset.rating), e.timeStamp, "click"));
      });
    }
  }
  RatingPlugin.info = {
    name: "toonface-rating",
    version: "1.0.0",
    parameters: {
      question: { type: PT.OBJECT, default: null }, // {text, low, high}
      prompt: { type: PT.STRING, default: "" },
      points: { type: PT.INT, default: 7 },
    },
    data: {},
  };

  /** Plays a clip muted before the experiment: frames must be shown, advance in time and not be black. */
  class CheckPlugin {
    constructor(jsPsych) {
      this.jsPsych = jsPsych;
    }

    trial(display, trial) {
      display.innerHTML = `<div class="tf-message">${para(trial.texts.checking)}</div>`;
      const box = document.createElement("div");
      box.className = "tf-stage tf-check";
      display.appendChild(box);
      const clip = trial.clip;
      const opts = { audio: false, volume: 0, height: "20vh", texts: trial.texts };
      playClip(this.jsPsych, box, clip, opts, (r) => {
        const need = Math.min(3, clip.frames);
        let reason = null;
        if (r.ended === "error") reason = "the video could not be decoded";
        else if (r.shown < need) reason = `only ${r.shown} of ${clip.frames} frames were shown`;
        else if (!r.advancing) reason = "the video time did not advance";
        else if (!r.bright) reason = "the frames stayed black";
        display.innerHTML = "";
        this.jsPsych.finishTrial({
          ok: reason === null,
          reason: reason,
          shown: r.shown,
          dropped: r.dropped,
          max_luma: r.max_luma,
          advancing: r.advancing,
          ended: r.ended,
          rvfc: r.rvfc,
          clip_id: trial.clip_id,
        });
      });
    }
  }
  CheckPlugin.info = {
    name: "toonface-check",
    version: "1.0.0",
    parameters: {
      clip: { type: PT.OBJECT, default: null },
      clip_id: { type: PT.STRING, default: "" },
      texts: { type: PT.OBJECT, default: {} },
    },
    data: {},
  };

  window.ToonfacePlugins = { ClipPlugin, RatingPlugin, CheckPlugin, FrameWatch, esc, para, unixSeconds };
})();
