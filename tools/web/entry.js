// The parts of three.js the mpeg4fa web player uses, exposed as one global (window.MPEG4FA_THREE) so that
// the page runs as a classic script: module scripts and fetch() are blocked on file:// pages.
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

globalThis.MPEG4FA_THREE = { THREE, GLTFLoader, OrbitControls };
