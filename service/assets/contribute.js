// The upload page's script (served at /assets/contribute.js; no inline script runs under the
// pages' Content-Security-Policy). Without it the forms send their files as plain multipart
// forms. With it, each form's files are checked (a photo or video, not too large), stills are
// hashed so that those the server already has are not sent again, and the rest go to the
// server resumably with tus-js-client: a cut connection, a phone asleep or a server restart
// only pauses an upload, which goes on from the server's offset. Then the form is sent with
// the uploads' ids in place of the files. Progress is written per file into the form's
// aria-live list.
(function () {
  "use strict";
  var config = document.getElementById("upload-config");
  if (!config || !window.tus || !window.tus.isSupported || !window.fetch) {
    return;
  }
  var chunkSize = Number(config.dataset.chunkSize) || 4194304;
  var maxBytes = Number(config.dataset.maxBytes) || Infinity;
  var endpoint = config.dataset.endpoint;
  // A pause before each upload request, in milliseconds (a slow link, for trying resumption).
  var delay = Number(config.dataset.chunkDelay) || 0;
  // The largest still hashed in the browser (reading it whole is cheap up to here).
  var HASH_LIMIT = 64 * 1024 * 1024;
  var MEDIA_EXTENSIONS = /\.(jpe?g|png|heic|heif|avif|mp4|m4v|mov)$/i;

  function megabytes(bytes) {
    return (bytes / (1024 * 1024)).toFixed(1) + " MB";
  }

  function isMedia(file) {
    var type = file.type || "";
    return type.indexOf("image/") === 0 || type.indexOf("video/") === 0 ||
      MEDIA_EXTENSIONS.test(file.name);
  }

  function isStill(file) {
    return (file.type || "").indexOf("image/") === 0 ||
      /\.(jpe?g|png|heic|heif|avif)$/i.test(file.name);
  }

  function hex(buffer) {
    var bytes = new Uint8Array(buffer);
    var out = "";
    for (var i = 0; i < bytes.length; i++) {
      out += (bytes[i] < 16 ? "0" : "") + bytes[i].toString(16);
    }
    return out;
  }

  function sha256(file) {
    if (!window.crypto || !window.crypto.subtle || file.size > HASH_LIMIT) {
      return Promise.resolve(null);
    }
    return file.arrayBuffer()
      .then(function (data) { return window.crypto.subtle.digest("SHA-256", data); })
      .then(hex)
      .catch(function () { return null; });
  }

  // Make and Model from a JPEG's EXIF (APP1), read from the file's first 128 KiB.
  function exifPhone(file) {
    return file.slice(0, 131072).arrayBuffer().then(function (buffer) {
      var view = new DataView(buffer);
      if (view.byteLength < 4 || view.getUint16(0) !== 0xffd8) { return null; }
      var offset = 2;
      while (offset + 4 <= view.byteLength) {
        var marker = view.getUint16(offset);
        var size = view.getUint16(offset + 2);
        if (marker === 0xffe1 && view.getUint32(offset + 4) === 0x45786966) {
          return readTiff(view, offset + 10);
        }
        if ((marker & 0xff00) !== 0xff00 || marker === 0xffda) { return null; }
        offset += 2 + size;
      }
      return null;
    }).catch(function () { return null; });
  }

  function readTiff(view, start) {
    if (start + 8 > view.byteLength) { return null; }
    var little = view.getUint16(start) === 0x4949;
    var u16 = function (at) { return view.getUint16(at, little); };
    var u32 = function (at) { return view.getUint32(at, little); };
    var ifd = start + u32(start + 4);
    if (ifd + 2 > view.byteLength) { return null; }
    var found = {};
    var count = u16(ifd);
    for (var i = 0; i < count; i++) {
      var entry = ifd + 2 + i * 12;
      if (entry + 12 > view.byteLength) { break; }
      var tag = u16(entry);
      if ((tag === 0x010f || tag === 0x0110) && u16(entry + 2) === 2) {
        var length = u32(entry + 4);
        var at = length <= 4 ? entry + 8 : start + u32(entry + 8);
        var text = "";
        for (var j = 0; j < length && at + j < view.byteLength; j++) {
          var c = view.getUint8(at + j);
          if (c === 0) { break; }
          text += String.fromCharCode(c);
        }
        found[tag === 0x010f ? "make" : "model"] = text.trim();
      }
    }
    return found.make || found.model ? found : null;
  }

  var stillsInput = document.getElementById("files");
  if (stillsInput) {
    stillsInput.addEventListener("change", function () {
      var first = Array.prototype.find.call(stillsInput.files, function (f) {
        return /jpe?g$/i.test(f.type) || /\.jpe?g$/i.test(f.name);
      });
      if (!first) { return; }
      exifPhone(first).then(function (phone) {
        if (!phone) { return; }
        var make = document.getElementById("phone_make");
        var model = document.getElementById("phone_model");
        if (make && phone.make) { make.value = phone.make; }
        if (model && phone.model) { model.value = phone.model; }
      });
    });
  }

  function item(list, name) {
    var li = document.createElement("li");
    li.textContent = name + ": waiting";
    list.appendChild(li);
    return li;
  }

  function say(li, name, text, failed) {
    li.textContent = name + ": " + text;
    if (failed) { li.className = "failed"; }
  }

  function serverMessage(error) {
    var response = error && error.originalResponse;
    if (response) {
      try {
        var body = JSON.parse(response.getBody());
        if (body && body.error && body.error.message) { return body.error.message; }
      } catch (e) { /* not JSON */ }
      return "the server answered " + response.getStatus();
    }
    return "the upload failed (" + (error && error.message ? error.message : "no network") + ")";
  }

  function hidden(form, name, value) {
    var input = document.createElement("input");
    input.type = "hidden";
    input.name = name;
    input.value = value;
    form.appendChild(input);
  }

  function askMissing(hashes) {
    if (hashes.length === 0) { return Promise.resolve({}); }
    return fetch("/contribute/missing", {
      method: "POST",
      credentials: "same-origin",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ sha256: hashes })
    }).then(function (response) {
      if (!response.ok) { throw new Error("status " + response.status); }
      return response.json();
    }).then(function (answer) {
      var missing = {};
      answer.missing.forEach(function (m) { missing[m.sha256] = m; });
      return missing;
    }).catch(function () { return null; });
  }

  function upload(file, sha, resumeAt, li) {
    return new Promise(function (resolve) {
      var metadata = { filename: file.name, filetype: file.type || "" };
      if (sha) { metadata.sha256 = sha; }
      var lastStep = -1;
      var options = {
        endpoint: endpoint,
        chunkSize: chunkSize,
        retryDelays: [0, 500, 1000, 2000, 3000, 5000, 5000, 10000, 10000, 20000, 30000, 60000],
        metadata: metadata,
        removeFingerprintOnSuccess: true,
        onBeforeRequest: function (request) {
          if (delay > 0 && request.getMethod() === "PATCH") {
            return new Promise(function (resolve) { setTimeout(resolve, delay); });
          }
          return undefined;
        },
        onProgress: function (sent, total) {
          var step = total > 0 ? Math.floor((sent / total) * 10) : 0;
          if (step !== lastStep) {
            lastStep = step;
            say(li, file.name, "uploading, " + step * 10 + " %");
          }
        },
        onError: function (error) {
          say(li, file.name, "not sent: " + serverMessage(error), true);
          resolve(null);
        },
        onSuccess: function () {
          say(li, file.name, "uploaded");
          resolve(upload.url.split("/").pop());
        }
      };
      if (resumeAt) { options.uploadUrl = resumeAt; }
      var upload = new window.tus.Upload(file, options);
      if (resumeAt) {
        upload.start();
        return;
      }
      upload.findPreviousUploads().then(function (previous) {
        if (previous.length > 0) { upload.resumeFromPreviousUpload(previous[0]); }
        upload.start();
      });
    });
  }

  function send(form) {
    var inputs = Array.prototype.filter.call(form.querySelectorAll("input[type=file]"),
      function (input) { return input.files && input.files.length > 0; });
    var list = form.querySelector("ul.progress");
    var button = form.querySelector("button[type=submit]");
    var jobs = [];
    inputs.forEach(function (input) {
      var media = input.name === "files" || input.name === "video";
      Array.prototype.forEach.call(input.files, function (file) {
        var li = item(list, file.name);
        if (media && !isMedia(file)) {
          say(li, file.name, "not a photo or video, so not sent", true);
        } else if (file.size > maxBytes) {
          say(li, file.name, "too large (" + megabytes(file.size) + "; this server takes at most " +
            megabytes(maxBytes) + "), so not sent", true);
        } else if (file.size === 0) {
          say(li, file.name, "empty, so not sent", true);
        } else {
          jobs.push({ input: input.name, file: file, li: li });
        }
      });
    });
    if (jobs.length === 0) { return Promise.resolve(false); }
    var sent = 0;
    return Promise.all(jobs.map(function (job) {
      if (!isStill(job.file)) { return Promise.resolve(null); }
      say(job.li, job.file.name, "checking");
      return sha256(job.file).then(function (sha) { job.sha = sha; });
    })).then(function () {
      var hashes = jobs.filter(function (j) { return j.sha; }).map(function (j) { return j.sha; });
      return askMissing(hashes);
    }).then(function (missing) {
      var chain = Promise.resolve();
      jobs.forEach(function (job) {
        chain = chain.then(function () {
          if (job.sha && missing && !missing[job.sha]) {
            say(job.li, job.file.name, "already on the server, not sent again");
            hidden(form, job.input + ".known", job.sha + " " + job.file.name);
            sent++;
            return null;
          }
          var resumeAt = job.sha && missing && missing[job.sha] && missing[job.sha].upload;
          return upload(job.file, job.sha, resumeAt, job.li).then(function (id) {
            if (id) {
              hidden(form, job.input + ".upload", id);
              sent++;
            }
          });
        });
      });
      return chain;
    }).then(function () {
      if (button) { button.disabled = false; }
      return sent > 0;
    });
  }

  Array.prototype.forEach.call(document.querySelectorAll("form.upload"), function (form) {
    form.addEventListener("submit", function (event) {
      event.preventDefault();
      if (form.dataset.sending === "yes") { return; }
      form.dataset.sending = "yes";
      var list = form.querySelector("ul.progress");
      list.textContent = "";
      Array.prototype.forEach.call(form.querySelectorAll("input[type=hidden]"), function (h) {
        if (/\.(known)$/.test(h.name)) { h.remove(); }
      });
      send(form).then(function (any) {
        form.dataset.sending = "";
        if (!any) {
          item(list, "Nothing").textContent = "Nothing was sent: choose other files.";
          return;
        }
        Array.prototype.forEach.call(form.querySelectorAll("input[type=file]"), function (input) {
          input.required = false;
          input.disabled = true;
        });
        var done = document.createElement("li");
        done.textContent = "All files are on the server; sending the form.";
        list.appendChild(done);
        form.submit();
      });
    });
  });
})();
