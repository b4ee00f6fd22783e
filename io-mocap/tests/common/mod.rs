pub mod many_params;
