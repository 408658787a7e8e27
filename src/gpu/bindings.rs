//! Every pass's bindings, declared once on the Rust side by the names the WGSL gives them:
//! a bind group is made from buffers named like the shader's variables ([`Entry::bind`]), and
//! `tests/gpu.rs` checks these lists against what naga finds in each shader (declared, in
//! order, and used by each entry point), so a binding added, removed or reordered on one side
//! only fails a test. The device limits the GPU path needs are derived from here.

/// How a shader reads a binding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Uniform,
    /// Read-only storage.
    Storage,
    /// Read-write storage.
    StorageRw,
}

/// `@group(0) @binding(n) var ... name`, `n` its position in [`Shader::bindings`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    pub name: &'static str,
    pub kind: Kind,
}

const fn uniform(name: &'static str) -> Binding {
    Binding { name, kind: Kind::Uniform }
}

const fn storage(name: &'static str) -> Binding {
    Binding { name, kind: Kind::Storage }
}

const fn storage_rw(name: &'static str) -> Binding {
    Binding { name, kind: Kind::StorageRw }
}

/// A WGSL file of `shaders/` and the bindings it declares in group 0.
#[derive(Debug)]
pub struct Shader {
    pub name: &'static str,
    pub source: &'static str,
    pub bindings: &'static [Binding],
}

/// An entry point and the bindings it uses.
#[derive(Debug)]
pub struct Entry {
    pub shader: &'static Shader,
    pub name: &'static str,
    pub uses: Uses,
}

/// Which of its shader's bindings an entry point uses.
#[derive(Debug)]
pub enum Uses {
    All,
    /// These, by name, in binding order.
    Only(&'static [&'static str]),
}

/// `shader!("name": kind binding, ...)`: `shaders/name.wgsl` and its bindings in order.
macro_rules! shader {
    ($name:literal: $($kind:ident $binding:ident),* $(,)?) => {
        Shader {
            name: $name,
            source: include_str!(concat!("../../shaders/", $name, ".wgsl")),
            bindings: &[$($kind(stringify!($binding))),*],
        }
    };
}

pub const MAP_BUILD: Shader = shader!("map_build": uniform params, storage_rw rays, storage_rw visible);
pub const FRAME_EVIDENCE: Shader = shader!("frame_evidence":
    uniform params, storage depth_in, storage robot_in, storage_rw evidence_depth, storage_rw observed);
pub const FREE_MINIMA: Shader = shader!("free_minima": storage level, storage_rw evidence_depth);
pub const QUERY: Shader = shader!("query":
    storage params, storage boundaries, uniform secondaries, storage rays, storage visible,
    storage evidence_depth, storage observed, storage points, storage_rw partials, storage_rw verdicts,
    storage tiles);
pub const QUERY_REDUCE: Shader = shader!("query_reduce":
    storage params, storage points, storage partials, storage_rw accums);

pub const ROBOT_BODY: Shader = shader!("robot_body":
    uniform params, storage tile_start, storage tile_entries, storage triangles, storage_rw body);

/// Every WGSL file of the GPU path.
pub const SHADERS: [&Shader; 6] = [&MAP_BUILD, &FRAME_EVIDENCE, &FREE_MINIMA, &QUERY, &QUERY_REDUCE, &ROBOT_BODY];

pub const CORNER_RAYS: Entry = Entry { shader: &MAP_BUILD, name: "corner_rays", uses: Uses::Only(&["params", "rays"]) };
pub const VISIBLE_INTERVALS: Entry = Entry { shader: &MAP_BUILD, name: "visible_intervals", uses: Uses::All };
pub const FRAME_EVIDENCE_ENTRY: Entry = Entry { shader: &FRAME_EVIDENCE, name: "frame_evidence", uses: Uses::All };
pub const FREE_MINIMA_ENTRY: Entry = Entry { shader: &FREE_MINIMA, name: "free_minima", uses: Uses::All };
pub const QUERY_ENTRY: Entry = Entry { shader: &QUERY, name: "query", uses: Uses::All };
pub const QUERY_REDUCE_ENTRY: Entry = Entry { shader: &QUERY_REDUCE, name: "query_reduce", uses: Uses::All };
pub const ROBOT_BODY_ENTRY: Entry = Entry { shader: &ROBOT_BODY, name: "robot_body", uses: Uses::All };

/// Every entry point of the GPU path.
pub const ENTRIES: [&Entry; 7] = [
    &CORNER_RAYS,
    &VISIBLE_INTERVALS,
    &FRAME_EVIDENCE_ENTRY,
    &FREE_MINIMA_ENTRY,
    &QUERY_ENTRY,
    &QUERY_REDUCE_ENTRY,
    &ROBOT_BODY_ENTRY,
];

impl Entry {
    /// `(binding number, binding)` of each binding the entry point uses, in binding order.
    pub fn bindings(&self) -> Vec<(u32, Binding)> {
        let all = self.shader.bindings.iter().copied().enumerate().map(|(n, b)| (n as u32, b));
        match self.uses {
            Uses::All => all.collect(),
            Uses::Only(names) => {
                let used: Vec<_> = all.filter(|(_, b)| names.contains(&b.name)).collect();
                assert_eq!(
                    used.len(),
                    names.len(),
                    "{}: a name in `uses` is not a binding of {}.wgsl",
                    self.name,
                    self.shader.name
                );
                used
            }
        }
    }

    /// The names of the bindings the entry point uses, in binding order.
    pub fn used_names(&self) -> Vec<&'static str> {
        self.bindings().into_iter().map(|(_, b)| b.name).collect()
    }

    /// Storage bindings the entry point uses.
    pub fn storage_count(&self) -> u32 {
        self.bindings().iter().filter(|(_, b)| b.kind != Kind::Uniform).count() as u32
    }

    /// A bind group of `buffers`, each named like the WGSL variable it binds. A missing, extra
    /// or misnamed buffer is a bug of the GPU path's host code (a panic, not an input error).
    pub fn bind(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        buffers: &[(&str, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        let given: Vec<&str> = buffers.iter().map(|(n, _)| *n).collect();
        assert_eq!(given, self.used_names(), "{}: buffers given against the bindings it uses", self.name);
        let entries: Vec<wgpu::BindGroupEntry> = self
            .bindings()
            .into_iter()
            .zip(buffers)
            .map(|((binding, _), (_, buffer))| wgpu::BindGroupEntry { binding, resource: buffer.as_entire_binding() })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(self.name), layout, entries: &entries })
    }
}

/// Storage bindings per shader stage the GPU path needs: the most any entry point uses.
pub fn storage_bindings_needed() -> u32 {
    ENTRIES.iter().map(|e| e.storage_count()).max().unwrap_or(0)
}
