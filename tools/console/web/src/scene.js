// The 3-D view: the arm from its URDF (urdf-loader; capsules where the URDF has no visual), the
// commanded pose as a ghost, the contact link and f_e, obstacles, the simulated hand, primitive
// paths and demonstrations. Everything in kitt's world frame (robot base, z up), in a group
// turned so that three.js's y-up camera sees z up.

import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import URDFLoader from 'urdf-loader';

const kLinkRadius = 0.06;          // m, the simulator's capsule radius (sim link_radius)
const kArrowMetresPerNewton = 0.01;
const kArrowMaxLength = 0.5;       // m
const kForceShown = 0.5;           // N: smaller estimates are noise, no arrow
const kArmColor = 0xb8c4d0;
const kContactColor = 0xff7f0e;

function capsuleBetween(a, b, radius, material) {
  const seg = new THREE.Vector3().subVectors(b, a);
  const len = seg.length();
  const geometry = len > 1e-6 ? new THREE.CapsuleGeometry(radius, len, 4, 16)
                              : new THREE.SphereGeometry(radius, 16, 12);
  const mesh = new THREE.Mesh(geometry, material);
  mesh.position.copy(a).addScaledVector(seg, 0.5);
  if (len > 1e-6) mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), seg.normalize());
  return mesh;
}

// True when @p a and @p b hold the same numbers (a state repeated draws nothing new).
function sameArray(a, b) {
  return !!a && !!b && a.length === b.length && a.every((x, i) => x === b[i]);
}

function hasVisual(link) {
  return link.children.some((c) => c.isURDFVisual && c.children.length > 0);
}

export class ArmScene {
  constructor(container) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x111820);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.01, 50);
    this.camera.position.set(1.8, 1.4, 1.8);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(-0.2, 0.5, 0);
    this.controls.update();
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x334455, 1.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(2, 4, 3);
    this.scene.add(sun);
    this.scene.add(new THREE.GridHelper(3, 30, 0x445566, 0x2a3440));
    this.world = new THREE.Group();
    this.world.rotation.x = -Math.PI / 2;  // world z up
    this.scene.add(this.world);
    this.world.add(new THREE.AxesHelper(0.2));

    this.robot = null;
    this.ghost = null;
    this.linkMaterials = new Map();  // link name -> its material (highlighting)
    this.contactLink = '';
    this.arrow = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.1,
                                       kContactColor, 0.05, 0.03);
    this.arrow.visible = false;
    this.world.add(this.arrow);
    this.obstacles = new THREE.Group();
    this.world.add(this.obstacles);
    this.obstacleKey = '';
    this.hand = new THREE.Mesh(new THREE.SphereGeometry(0.03, 16, 12),
                               new THREE.MeshStandardMaterial({ color: 0xf1c40f }));
    this.hand.visible = false;
    this.world.add(this.hand);
    this.handLine = new THREE.Line(new THREE.BufferGeometry(),
                                   new THREE.LineDashedMaterial({ color: 0xf1c40f, dashSize: 0.02, gapSize: 0.015 }));
    this.handLine.visible = false;
    this.world.add(this.handLine);
    // The simulated gripper's part (SIM_WORLD): a 3 cm cube, orange while held; the last part
    // put down stays as a grey cube where it went down.
    this.part = new THREE.Mesh(new THREE.BoxGeometry(0.03, 0.03, 0.03),
                               new THREE.MeshStandardMaterial({ color: 0x3498db }));
    this.part.name = 'part';
    this.part.visible = false;
    this.world.add(this.part);
    this.placed = new THREE.Mesh(new THREE.BoxGeometry(0.03, 0.03, 0.03),
                                 new THREE.MeshStandardMaterial({ color: 0x7f8c8d }));
    this.placed.name = 'placed part';
    this.placed.visible = false;
    this.world.add(this.placed);
    this.paths = new Map();  // primitive name -> lines, oldest first
    this.demos = [];

    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    // Drawn only when something changed (a new state, the camera moved): an idle console
    // costs the browser nothing.
    this.dirty = true;
    this.controls.addEventListener('change', () => { this.dirty = true; });
    this.frames = 0;
    const loop = () => {
      if (this.beforeRender) this.beforeRender();
      if (this.dirty) {
        this.dirty = false;
        this.renderer.render(this.scene, this.camera);
        if (this.onRendered) this.onRendered();
        this.frames += 1;
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  resize() {
    const w = Math.max(this.container.clientWidth, 1);
    const h = Math.max(this.container.clientHeight, 1);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  // Loads the URDF served at @p url (meshes relative to it); resolves when the arm is in the
  // scene.
  async loadRobot(url) {
    const response = await fetch(url);
    if (!response.ok) throw new Error(`GET ${url}: ${response.status}`);
    const text = await response.text();
    const base = url.substring(0, url.lastIndexOf('/'));
    // Meshes load after parse(): draw again when they are in.
    const loader = new URDFLoader(new THREE.LoadingManager(() => { this.dirty = true; }));
    loader.packages = base;
    loader.workingPath = base + '/';
    this.robot = loader.parse(text);
    this.ghost = loader.parse(text);
    this.addCapsules(this.robot, (name) => {
      const m = new THREE.MeshStandardMaterial({ color: kArmColor, roughness: 0.6, metalness: 0.1 });
      this.linkMaterials.set(name, m);
      return m;
    });
    const ghostMaterial = new THREE.MeshBasicMaterial({ color: 0x3fa9f5, transparent: true,
                                                        opacity: 0.25, depthWrite: false });
    this.addCapsules(this.ghost, () => ghostMaterial);
    this.ghost.traverse((o) => { if (o.isMesh) o.material = ghostMaterial; });
    this.ghost.visible = false;
    this.world.add(this.robot);
    this.world.add(this.ghost);
    this.dirty = true;
  }

  addCapsules(robot, materialFor) {
    for (const [name, link] of Object.entries(robot.links)) {
      if (hasVisual(link)) continue;
      const joints = link.children.filter((c) => c.isURDFJoint);
      const origin = new THREE.Vector3();
      const material = materialFor(name);
      if (joints.length === 0) {
        if (link.parent && link.parent.isURDFJoint) {  // the tip: a flange disc
          const disc = new THREE.Mesh(new THREE.CylinderGeometry(0.04, 0.04, 0.02, 24), material);
          disc.rotation.x = Math.PI / 2;
          link.add(disc);
        }
        continue;
      }
      for (const j of joints) {
        if (j.position.length() < 1e-6) continue;
        link.add(capsuleBetween(origin, j.position, kLinkRadius, material));
      }
    }
  }

  setJoints(names, q) {
    if (!this.robot || sameArray(q, this.shownJoints)) return;
    this.dirty = true;
    this.shownJoints = q.slice();
    names.forEach((n, i) => { if (i < q.length) this.robot.setJointValue(n, q[i]); });
  }

  setGhost(names, q) {
    if (!this.ghost) return;
    const visible = !!q && q.length === names.length;
    if (visible === this.ghost.visible && (!visible || sameArray(q, this.shownGhost))) return;
    this.dirty = true;
    this.ghost.visible = visible;
    this.shownGhost = visible ? q.slice() : null;
    if (visible) names.forEach((n, i) => this.ghost.setJointValue(n, q[i]));
  }

  // The joint angles the model shows, rad, in the order of @p names.
  jointAngles(names) {
    if (!this.robot) return [];
    return names.map((n) => (this.robot.joints[n] ? this.robot.joints[n].angle : NaN));
  }

  setContact(controller) {
    const key = controller ? JSON.stringify([controller.contact_link, controller.force_external,
                                             controller.contact_point]) : '';
    if (key === this.shownContact) return;
    this.shownContact = key;
    this.dirty = true;
    const link = controller ? controller.contact_link : '';
    if (link !== this.contactLink) {
      const old = this.linkMaterials.get(this.contactLink);
      if (old) old.color.setHex(kArmColor);
      const now = this.linkMaterials.get(link);
      if (now) now.color.setHex(kContactColor);
      this.contactLink = link;
    }
    const f = controller ? controller.force_external : null;
    const norm = controller ? controller.force_norm : 0;
    this.arrow.visible = !!f && norm > kForceShown;
    if (this.arrow.visible) {
      const dir = new THREE.Vector3(f[0], f[1], f[2]).normalize();
      this.arrow.position.set(...controller.contact_point);
      this.arrow.setDirection(dir);
      this.arrow.setLength(Math.min(kArrowMaxLength, 0.05 + kArrowMetresPerNewton * norm), 0.05, 0.03);
    }
  }

  contactShown() {
    // In kitt's world frame (the arrow is in the world group); an ArrowHelper points along its +y.
    const dir = new THREE.Vector3(0, 1, 0).applyQuaternion(this.arrow.quaternion);
    const m = this.linkMaterials.get(this.contactLink);
    return { link: this.contactLink, linkHighlighted: !!m && m.color.getHex() === kContactColor,
             arrowVisible: this.arrow.visible,
             arrowOrigin: this.arrow.position.toArray(), arrowDirection: dir.toArray() };
  }

  setWorld(world) {
    this.dirty = true;
    const key = JSON.stringify(world.obstacles);
    if (key !== this.obstacleKey) {
      this.obstacleKey = key;
      this.obstacles.clear();
      const material = new THREE.MeshStandardMaterial({ color: 0x8e44ad, transparent: true, opacity: 0.7 });
      for (const o of world.obstacles) {
        const a = new THREE.Vector3(...o.p0);
        const b = new THREE.Vector3(...o.p1);
        const mesh = capsuleBetween(a, o.kind === 'capsule' ? b : a, o.radius, material);
        mesh.name = o.name;
        this.obstacles.add(mesh);
      }
    }
    const h = world.human;
    this.hand.visible = !!h && h.active;
    this.handLine.visible = this.hand.visible;
    if (this.hand.visible) {
      this.hand.position.set(...h.point);
      this.handLine.geometry.setFromPoints([new THREE.Vector3(...h.point), new THREE.Vector3(...h.target)]);
      this.handLine.computeLineDistances();
    }
    const g = world.gripper;
    this.part.visible = !!g && g.part_present;
    if (this.part.visible) {
      this.part.position.set(...g.part_position);
      this.part.material.color.setHex(g.part_held ? 0xe67e22 : 0x3498db);
    }
    this.placed.visible = !!g && g.parts_placed > 0;
    if (this.placed.visible) this.placed.position.set(...g.last_placed);
  }

  partShown() {
    return { visible: this.part.visible, held: this.part.material.color.getHex() === 0xe67e22,
             position: this.part.position.toArray(), placedVisible: this.placed.visible,
             placed: this.placed.position.toArray() };
  }

  // A primitive version's reference path; earlier versions of the same primitive fade.
  addPrimitive(ev, keep = 4) {
    this.dirty = true;
    if (!ev.path || ev.path.length < 2) return;
    const lines = this.paths.get(ev.name) || [];
    const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(ev.path.map((p) => new THREE.Vector3(...p))),
                                new THREE.LineBasicMaterial({ color: ev.name === 'ee' ? 0x2ecc71 : 0x1abc9c, transparent: true }));
    lines.push(line);
    this.world.add(line);
    while (lines.length > keep) this.world.remove(lines.shift());
    lines.forEach((l, i) => { l.material.opacity = i === lines.length - 1 ? 1.0 : 0.2 + 0.15 * i; });
    this.paths.set(ev.name, lines);
  }

  addDemonstration(ev, keep = 12) {
    this.dirty = true;
    if (!ev.path || ev.path.length < 2) return;
    const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(ev.path.map((p) => new THREE.Vector3(...p))),
                                new THREE.LineBasicMaterial({ color: ev.kind === 'refinement' ? 0xe67e22 : 0x95a5a6,
                                                              transparent: true, opacity: 0.6 }));
    this.demos.push(line);
    this.world.add(line);
    while (this.demos.length > keep) this.world.remove(this.demos.shift());
  }
}
